"""sim.bench — the in-process benchmarks and the pieces a new benchmark is built from.

The benches (lockstep and seeded: the same arguments give the same numbers):

- :mod:`sim.bench.paper` — the paper's Table 2 and the Koren–Borenstein layouts;
- :mod:`sim.bench.dynamic` — soccer-field scenes with K scripted movers.

The pieces (each module's docstring gives its small API):

- :mod:`sim.bench.episode` — ``run_episode(scenario, method, seed)`` → the run and its metrics
  (``episode_metrics``), ``summarize_episodes`` (success with its Wilson interval, collisions,
  crash fouls, T/T* of a group of episodes), ``with_noise``;
- :mod:`sim.bench.stats` — ``stat`` (mean ± sample sd), ``wilson_interval``;
- :mod:`sim.bench.tables` — ``write_table`` (``table.md`` + ``table.json``), the markdown pieces,
  ``Target``, ``METHOD_LABELS``, ``git_commit``;
- :mod:`sim.bench.pool` — ``run_tasks``: a function over tasks in up to two worker processes,
  with a progress bar and a callback per result;
- :mod:`sim.bench.traces` — ``trace_run``: one robot's planner diagnostics per tick (figures).

A new bench is a module with a task dataclass (what varies: scenario, method, seed, …), a
module-level ``run_…_task(task) -> record`` built on ``run_episode`` (so ``run_tasks`` can send
it to the workers), a ``…_rows(records)`` grouping records into rows (``summarize_episodes`` or
``stat`` per group), and a ``write_…_table`` built on ``write_table``.
"""
