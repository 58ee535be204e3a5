"""Run a bench's episodes in worker processes, with a progress bar.

``run_tasks(fn, tasks, jobs=2, progress=True, desc="bench x", on_result=append)`` maps ``fn``
over ``tasks`` in at most two worker processes (the machine's budget; ``jobs=1`` runs in this
process) and returns the results in order of completion (sort them by task if order matters).
``fn`` must be a module-level function and each task picklable (a frozen dataclass), since both
are sent to the workers; ``on_result`` is called in this process as each result arrives, e.g.
to append it to an ``episodes.jsonl`` so that an interrupted run keeps what it did.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import sys
from collections.abc import Callable, Iterator, Sequence
from typing import TypeVar

__all__ = ["MAX_JOBS", "run_tasks"]

T = TypeVar("T")
R = TypeVar("R")

MAX_JOBS = 2


def run_tasks(
    fn: Callable[[T], R],
    tasks: Sequence[T],
    *,
    jobs: int = 1,
    progress: bool = False,
    desc: str = "",
    on_result: Callable[[R], None] | None = None,
) -> list[R]:
    """``fn`` over ``tasks`` (in order of completion), in ``jobs`` ≤ 2 worker processes."""
    jobs = max(1, min(int(jobs), MAX_JOBS, len(tasks) or 1))
    bar = None
    if progress:
        from tqdm import tqdm  # type: ignore[import-untyped]

        bar = tqdm(total=len(tasks), desc=desc, unit="ep", file=sys.stderr, dynamic_ncols=True)
    out: list[R] = []
    try:
        with contextlib.ExitStack() as stack:
            if jobs == 1:
                results: Iterator[R] = map(fn, tasks)
            else:
                ctx = mp.get_context("fork" if sys.platform.startswith("linux") else "spawn")
                pool = stack.enter_context(ctx.Pool(jobs))
                results = pool.imap_unordered(fn, tasks, chunksize=1)
            for r in results:
                out.append(r)
                if on_result is not None:
                    on_result(r)
                if bar is not None:
                    bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    return out
