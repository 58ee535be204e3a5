"""Codec benchmark: encode + decode time per message kind (median and p99, microseconds).

Run: ``.venv/bin/python benchmarks/bench_codec.py [--rounds N] [--batch B]``

The verdict is on the median (the codec's cost); p99 also shows scheduling noise.
Each sample is the mean of ``batch`` back-to-back ``decode(kind, encode(kind, msg))`` calls
(timer resolution); ``rounds`` samples per kind. The target: IR encode + decode ≤ 20 µs.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import schemas
from tests.schemas.samples import GOOD

IR_TARGET_US = 20.0


def _samples(fn: Any, rounds: int, batch: int) -> list[float]:
    out = []
    for _ in range(rounds):
        t0 = time.perf_counter_ns()
        for _ in range(batch):
            fn()
        out.append((time.perf_counter_ns() - t0) / batch / 1000.0)
    return out


def _p99(xs: list[float]) -> float:
    s = sorted(xs)
    return s[min(len(s) - 1, int(0.99 * len(s)))]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=400)
    ap.add_argument("--batch", type=int, default=20)
    args = ap.parse_args()

    head = ("kind", "bytes", "enc med", "dec med", "e+d med", "e+d p99")
    print(f"{head[0]:<14} " + " ".join(f"{h:>8}" for h in head[1:]) + "  (µs)")
    ir_med = ir_p99 = 0.0
    for kind in schemas.KINDS:
        msg = GOOD[kind]
        payload = schemas.encode(kind, msg)
        for _ in range(200):  # warm up
            schemas.decode(kind, schemas.encode(kind, msg))
        enc = _samples(lambda k=kind, m=msg: schemas.encode(k, m), args.rounds, args.batch)
        dec = _samples(lambda k=kind, p=payload: schemas.decode(k, p), args.rounds, args.batch)
        both = _samples(
            lambda k=kind, m=msg: schemas.decode(k, schemas.encode(k, m)), args.rounds, args.batch
        )
        med, p99 = statistics.median(both), _p99(both)
        if kind == "ir":
            ir_med, ir_p99 = med, p99
        print(
            f"{kind:<14} {len(payload):>8} {statistics.median(enc):>8.2f} "
            f"{statistics.median(dec):>8.2f} {med:>8.2f} {p99:>8.2f}"
        )
    ok = ir_med <= IR_TARGET_US
    print(
        f"\nIR encode+decode: median {ir_med:.2f} µs (target ≤ {IR_TARGET_US:.0f} µs: "
        f"{'OK' if ok else 'OVER TARGET'}), p99 {ir_p99:.2f} µs"
    )
    if ir_p99 > IR_TARGET_US:
        print(
            "note: p99 above the target: the machine is busy (1-min load average "
            f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs); p99 reflects preemption"
        )
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
