"""``pfoa-soccer run`` and ``pfoa-soccer scenarios``."""

from __future__ import annotations

import json
import sys
import types
from pathlib import Path
from typing import Any

import pytest

from services.cli import build_parser, main
from sim.runner import run_inproc
from sim.scenarios import builtin_names
from tests.services.conftest import SHORT


def test_run_defaults_are_zenoh_and_the_soccer_match() -> None:
    args = build_parser().parse_args(["run"])
    assert args.transport == "zenoh"
    assert args.scenario == "soccer-movers"
    assert args.seed == 0 and args.planner is None and not args.no_progress


def test_run_inproc_prints_the_table_and_writes_results(
    short_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    argv = ["run", "--transport", "inproc", "--scenario", str(short_file), "--seed", "4"]
    rc = main([*argv, "--out", str(out), "--planner", "pfoa", "--no-progress"])
    printed = capsys.readouterr().out
    assert rc == 0
    data = json.loads((out / "results.json").read_text())
    assert data["scenario"] == "cli-short" and data["seed"] == 4 and data["planner"] == "pfoa"
    (r1,) = data["robots"]
    assert r1["id"] == "r1" and r1["reached"] is True
    assert (out / "trajectory.npz").is_file()
    assert (out / "match.png").read_bytes()[:4] == b"\x89PNG"
    assert f"picture: {out / 'match.png'}" in printed
    assert not (out / "match.gif").exists() and "animation:" not in printed  # only if asked
    assert "cli-short" in printed
    assert any(line.startswith("r1 ") for line in printed.splitlines())
    assert str(out / "results.json") in printed


def test_run_animate_writes_the_gif(
    short_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    argv = ["run", "--transport", "inproc", "--scenario", str(short_file), "--animate"]
    assert main([*argv, "--out", str(out), "--no-progress"]) == 0
    assert (out / "match.gif").read_bytes()[:6] == b"GIF89a"
    assert f"animation: {out / 'match.gif'}" in capsys.readouterr().out


def test_animate_makes_the_gif_of_a_run_folder_after_the_fact(
    short_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    argv = ["run", "--transport", "inproc", "--scenario", str(short_file)]
    assert main([*argv, "--out", str(out), "--no-progress"]) == 0
    assert not (out / "match.gif").exists()
    # the scenario was a file: results.json names it, not where it is
    assert main(["animate", str(out), "--no-progress"]) == 2
    assert "--scenario" in capsys.readouterr().err
    gif = tmp_path / "later.gif"
    rc = main(["animate", str(out), "--scenario", str(short_file), "--out", str(gif),
               "--max-frames", "5", "--no-progress"])  # fmt: skip
    assert rc == 0 and gif.read_bytes()[:6] == b"GIF89a"
    assert f"animation: {gif}" in capsys.readouterr().out
    assert main(["animate", str(tmp_path / "nothing")]) == 2


def test_run_record_needs_the_zenoh_transport(
    short_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["run", "--transport", "inproc", "--scenario", str(short_file), "--record"]
    assert main([*argv, "--out", str(tmp_path)]) == 2
    assert "--record and --view need --transport zenoh" in capsys.readouterr().err


def test_run_rejects_a_bad_scenario_with_file_and_field(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(SHORT.replace("duration_s = 20.0", "duration_s = -1.0"))
    rc = main(["run", "--transport", "inproc", "--scenario", str(bad), "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 2
    assert str(bad) in err and "duration_s" in err and "> 0" in err
    assert not (tmp_path / "results.json").exists()


def test_run_zenoh_calls_the_match_runner(
    short_file: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    calls: list[dict[str, Any]] = []

    def fake_run_match(scenario: Any, **kwargs: Any) -> Any:
        calls.append({"scenario": scenario, **kwargs})
        return run_inproc(scenario, seed=kwargs["seed"], planner=kwargs["planner"])

    fake = types.ModuleType("services.match")
    fake.run_match = fake_run_match  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "services.match", fake)
    out = tmp_path / "z"
    rc = main(["run", "--scenario", str(short_file), "--seed", "2", "--out", str(out)])
    assert rc == 0
    (call,) = calls
    assert call["scenario"].name == "cli-short"
    assert call["seed"] == 2 and call["planner"] is None
    assert call["out_dir"] == out and call["progress"] is True
    assert json.loads((out / "results.json").read_text())["seed"] == 2
    assert "cli-short" in capsys.readouterr().out
    assert "view" not in call and "record" not in call
    # --view serves the console on its default address, --record writes DIR/match.mcap
    argv = ["run", "--scenario", str(short_file), "--out", str(out), "--view", "--record"]
    assert main(argv) == 0
    assert calls[-1]["view"] == "127.0.0.1:8080"
    assert calls[-1]["record"] == out / "match.mcap"
    assert main([*argv[:-2], "--view", "0.0.0.0:9000"]) == 0
    assert calls[-1]["view"] == "0.0.0.0:9000" and "record" not in calls[-1]


def test_run_zenoh_without_the_match_module_says_so(
    short_file: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.setitem(sys.modules, "services.match", None)  # import fails
    rc = main(["run", "--scenario", str(short_file), "--out", str(tmp_path / "n")])
    err = capsys.readouterr().err
    assert rc == 2
    assert "--transport inproc" in err
    assert not (tmp_path / "n" / "results.json").exists()


def test_scenarios_lists_every_builtin_with_its_description(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["scenarios"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in lines] == list(builtin_names())
    assert any("Paper arena 1" in line for line in lines)


def test_scenarios_checks_files(
    short_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(SHORT + "bogus = 1\n")
    assert main(["scenarios", str(short_file)]) == 0
    assert "cli-short" in capsys.readouterr().out
    assert main(["scenarios", str(short_file), str(bad)]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "robots[0].bogus" in err and "unknown key" in err
