"""Run a bench's episodes in worker processes, with a progress bar.

``run_tasks(fn, tasks, jobs=2, progress=True, desc="bench x", on_result=append)`` maps ``fn``
over ``tasks`` in at most two worker processes (the machine's budget; ``jobs=1`` runs in this
process) and returns the results in order of completion (sort them by task if order matters).
``fn`` must be a module-level function and each task picklable (a frozen dataclass), since both
are sent to the workers; ``on_result`` is called in this process as each result arrives, e.g.
to append it to an ``episodes.jsonl`` so that an interrupted run keeps what it did.

``run_tasks_to_jsonl(fn, tasks, path, keep=records)`` does just that: it rewrites ``path`` with
the ``keep`` records (those of an earlier run to resume; none: an empty file), then appends each
new record (a JSON object, ``fn``'s result) as it arrives; ``read_jsonl(path)`` reads such a file
back, skipping a last line cut short by an interrupted run.
"""

from __future__ import annotations

import contextlib
import json
import multiprocessing as mp
import sys
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, TypeVar

__all__ = ["MAX_JOBS", "read_jsonl", "run_tasks", "run_tasks_to_jsonl"]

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


def run_tasks_to_jsonl(
    fn: Callable[[T], dict[str, Any]],
    tasks: Sequence[T],
    path: Path,
    *,
    keep: Sequence[Mapping[str, Any]] = (),
    jobs: int = 1,
    progress: bool = False,
    desc: str = "",
) -> list[dict[str, Any]]:
    """:func:`run_tasks`, with ``path`` holding ``keep`` and then every new record as it comes;
    returns the new records."""
    path.write_text("".join(json.dumps(r, allow_nan=False) + "\n" for r in keep), encoding="utf-8")
    with path.open("a", encoding="utf-8") as fh:

        def append(rec: dict[str, Any]) -> None:
            fh.write(json.dumps(rec, allow_nan=False) + "\n")
            fh.flush()

        return run_tasks(fn, tasks, jobs=jobs, progress=progress, desc=desc, on_result=append)


def read_jsonl(path: Path) -> list[dict[str, Any]]:
    """The records of a JSON-lines file ([] when there is none)."""
    out: list[dict[str, Any]] = []
    if not path.is_file():
        return out
    for line in path.read_text(encoding="utf-8").splitlines():
        line = line.strip()
        if not line:
            continue
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:
            continue  # a line cut short by an interrupted run
    return out
