"""benchmarks/compare_episodes.py: episodes matched by key, timing ignored, totals by hand."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))

import compare_episodes as ce  # benchmarks/ is not a package: on the path above


def _gen(layout: int, *, ok: bool = True, tt: float = 1.2, clear: float = 0.3, **kw: Any) -> dict:
    rec = {
        "family": "rooms",
        "layout": layout,
        "method": "pfoa",
        "noise": False,
        "success": ok,
        "t_over_tstar": tt if ok else None,
        "contacts": 0,
        "min_clearance_m": clear,
        "sharp_turns": 0,
        "stuck_s": 0.0,
        "wall_s": 1.0,
        "cpu_s": 0.5,
        "layout_cpu_s": 0.25,
    }
    rec.update(kw)
    return rec


def _write(path: Path, recs: list[dict]) -> Path:
    path.write_text("".join(json.dumps(r) + "\n" for r in recs), encoding="utf-8")
    return path


def test_each_bench_s_episodes_have_their_own_key() -> None:
    assert ce.episode_key(_gen(3)) == ("generalize", "rooms", 3, "pfoa", False)
    dyn = {"k_movers": 10, "method": "pfoa", "episode": 7}
    assert ce.episode_key(dyn) == ("dynamic", 10, "pfoa", 7)
    swap = {"layout": "circle", "n": 12, "method": "pfoa", "fleet": "on", "episode": 2}
    assert ce.episode_key(swap) == ("swap", "circle", 12, "pfoa", "on", 2)
    with pytest.raises(ValueError, match="not an episode"):
        ce.episode_key({"seed": 1})


def test_timing_alone_leaves_an_episode_identical(tmp_path: Path) -> None:
    a = ce.load(_write(tmp_path / "a.jsonl", [_gen(0), _gen(1)]))
    b = ce.load(
        _write(
            tmp_path / "b.jsonl",
            [_gen(0, wall_s=9.0, cpu_s=7.0, layout_cpu_s=3.0), _gen(1, tt=1.3)],
        )
    )
    lines = ce.compare(a, b, show=5)
    assert lines[0] == "2 episodes in both, 1 identical; 0 only before, 0 only after"
    assert lines[1] == (
        "('generalize', 'rooms', 1, 'pfoa', False): {'success': True, 't_over_tstar': 1.2, "
        "'contacts': 0, 'min_clearance_m': 0.3} -> {'t_over_tstar': 1.3}"
    )


def test_a_difference_outside_the_outcome_is_named(tmp_path: Path) -> None:
    a = ce.load(_write(tmp_path / "a.jsonl", [_gen(0, sharp_turns=3)]))
    b = ce.load(_write(tmp_path / "b.jsonl", [_gen(0, sharp_turns=4)]))
    lines = ce.compare(a, b, show=5)
    assert lines[0] == "1 episodes in both, 0 identical; 0 only before, 0 only after"
    assert lines[1] == (
        "('generalize', 'rooms', 0, 'pfoa', False): {'success': True, 't_over_tstar': 1.2, "
        "'contacts': 0, 'min_clearance_m': 0.3} -> {}; also differ: sharp_turns"
    )


def test_family_rows_are_the_bench_s_by_hand() -> None:
    # 21 runs: 20 arrive at T/T* 1.0, 1.1, ..., 2.9 (the median of 20 values: the mean of the
    # 10th and 11th, (1.9 + 2.0)/2 = 1.95), one does not; clearances 0.01 .. 0.21 m: the 5th
    # percentile at rank 0.05·(21 − 1) = 1, the 2nd smallest, 0.02, the median the 11th, 0.11;
    # two runs with a contact
    recs = [_gen(k, tt=1.0 + 0.1 * k, clear=0.01 * (k + 1)) for k in range(20)]
    recs.append(_gen(20, ok=False, clear=0.21))
    recs[3]["contacts"] = 2
    recs[20]["contacts"] = 1
    eps = {ce.episode_key(r): r for r in recs}
    row = "20/21 arrived, 2 with contact, T/T* 1.950, clearance 0.110 / 0.020 m"
    lines = ce.compare(eps, eps, show=0)
    assert lines[1:] == [
        f"rooms pfoa noise=False: {row} -> {row}",
        f"all pfoa noise=False: {row} -> {row}",
    ]


def test_the_command_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    a = _write(tmp_path / "a.jsonl", [_gen(0), _gen(1, family="slalom")])
    b = _write(tmp_path / "b.jsonl", [_gen(0, ok=False), _gen(1, family="slalom")])
    assert ce.main([str(a), str(b)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "2 episodes in both, 1 identical; 0 only before, 0 only after"
    assert out[-1].startswith("all pfoa noise=False: 2/2 arrived, 0 with contact")
    assert "-> 1/2 arrived" in out[-1]
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"family": \n', encoding="utf-8")
    assert ce.main([str(a), str(bad)]) == 2
    assert "bad.jsonl:1: not JSON" in capsys.readouterr().err
    assert ce.main([str(a), str(tmp_path / "missing.jsonl")]) == 2
    with pytest.raises(SystemExit):
        ce.main([str(a), str(b), "--show", "-1"])
