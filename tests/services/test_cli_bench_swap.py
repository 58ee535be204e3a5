"""``pfoa-soccer bench swap`` end to end on a tiny run."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from services.cli import main


def test_bench_swap_tiny_run_writes_episodes_and_table(tmp_path: Path) -> None:
    out = tmp_path / "swap"
    rc = main(
        [
            "bench", "swap", "--out", str(out), "--sizes", "2", "--episodes", "1",
            "--methods", "apf", "--time-limit", "2", "--jobs", "1", "--no-progress",
        ]
    )  # fmt: skip
    assert rc == 0
    recs = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert sorted((r["layout"], r["n"]) for r in recs) == [("circle", 2), ("corridor", 2)]
    table = (out / "table.md").read_text()
    assert "| circle | 2 | Potential field | off | 1 |" in table
    assert json.loads((out / "table.json").read_text())["benchmark"] == "swap"


def test_bench_swap_fleet_on_for_a_planner_without_peers_fails(tmp_path: Path) -> None:
    args = ["bench", "swap", "--out", str(tmp_path), "--sizes", "2", "--episodes", "1"]
    args += ["--methods", "apf", "--fleet", "on", "--no-corridor", "--jobs", "1"]
    assert main([*args, "--no-progress"]) == 2


@pytest.mark.parametrize("sizes", ["1", "0,4", "x"])
def test_bench_swap_rejects_bad_sizes(tmp_path: Path, sizes: str) -> None:
    """Fewer than 2 robots (our check) or not integers (argparse's): exit code 2, no episodes."""
    try:
        rc = main(["bench", "swap", "--out", str(tmp_path), "--sizes", sizes, "--no-progress"])
    except SystemExit as exc:
        rc = int(exc.code or 0)
    assert rc == 2
    assert not (tmp_path / "episodes.jsonl").exists()
