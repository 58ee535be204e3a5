"""Outputs that do not collide, and one-line errors instead of tracebacks."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from services.cli import main
from services.commands.run import default_out_dir

ROOT = Path(__file__).resolve().parents[2]


def _run(short_file: Path, *extra: str) -> list[str]:
    return ["run", "--transport", "inproc", "--scenario", str(short_file), "--no-progress", *extra]


def test_the_default_run_folder_names_the_planner(
    short_file: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    assert default_out_dir("soccer-movers", None, 3) == Path("runs/soccer-movers-s3")
    assert default_out_dir("soccer-movers", "apf", 3) == Path("runs/soccer-movers-apf-s3")
    monkeypatch.chdir(tmp_path)
    assert main(_run(short_file, "--planner", "apf")) == 0
    assert (tmp_path / "runs" / "cli-short-apf-s0" / "results.json").is_file()


def test_out_naming_a_file_is_one_line(
    short_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    f = tmp_path / "a-file"
    f.write_text("x")
    assert main(_run(short_file, "--out", str(f))) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"error: --out {f} is a file, not a folder"]


def test_a_folder_another_live_run_writes_is_refused(
    short_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    out.mkdir()
    other = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (out / ".run.pid").write_text(f"{other.pid}\n")
        assert main(_run(short_file, "--out", str(out))) == 2
        err = capsys.readouterr().err
        assert f"being written by another run (pid {other.pid})" in err, err
        assert not (out / "results.json").exists()
    finally:
        other.kill()
        other.wait()
    # that run is gone: its stale claim does not block
    assert main(_run(short_file, "--out", str(out))) == 0
    assert not (out / ".run.pid").exists()


def test_stale_artefacts_of_an_earlier_run_are_removed(short_file: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    for name in ("match.gif", "score.json", "sim_stats.json"):
        (out / name).write_text("from an earlier run")
    assert main(_run(short_file, "--out", str(out))) == 0
    assert (out / "results.json").is_file()
    assert not (out / "match.gif").exists()  # not asked for this time
    assert not (out / "score.json").exists() and not (out / "sim_stats.json").exists()


def _pfoa(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k != "PFOA_REFEREE_DB"}
    return subprocess.run([str(ROOT / ".venv/bin/pfoa-soccer"), *args], cwd=cwd,
                          capture_output=True, text=True, timeout=120, env=env)  # fmt: skip


def _store_with_a_match(db: Path, match_id: str) -> None:
    from services.referee.store import RefereeStore

    db.parent.mkdir(parents=True, exist_ok=True)
    with RefereeStore(db) as store:
        store.ensure_match(match_id, "field0", scenario="soccer-2", settings={})


def test_referee_matches_finds_the_latest_run_or_says_where_to_look(tmp_path: Path) -> None:
    r = _pfoa("referee", "matches", cwd=tmp_path)
    assert r.returncode == 1
    assert "runs/<scenario>-s<seed>/referee.sqlite" in r.stderr and "--db" in r.stderr, r.stderr
    _store_with_a_match(tmp_path / "runs" / "old-s0" / "referee.sqlite", "old-match")
    _store_with_a_match(tmp_path / "runs" / "new-s0" / "referee.sqlite", "new-match")
    os.utime(tmp_path / "runs" / "old-s0" / "referee.sqlite", (1, 1))
    r = _pfoa("referee", "matches", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "new-match" in r.stdout and "old-match" not in r.stdout
    assert "runs/new-s0/referee.sqlite" in r.stderr


def test_export_into_a_missing_folder_is_one_line(tmp_path: Path) -> None:
    db = tmp_path / "referee.sqlite"
    _store_with_a_match(db, "m1")
    target = tmp_path / "no" / "such" / "dir" / "m1.json"
    r = _pfoa("referee", "export", "m1", "--db", str(db), "--out", str(target), cwd=tmp_path)
    assert r.returncode == 1
    assert r.stderr.strip().splitlines() == [
        f"error: cannot write {target}: folder {target.parent} does not exist"
    ]


def test_a_reader_that_leaves_is_no_traceback(tmp_path: Path) -> None:
    """``pfoa-soccer scenarios | head -1``."""
    r = subprocess.run(
        f"{ROOT / '.venv/bin/pfoa-soccer'} scenarios | head -1", shell=True, cwd=tmp_path,
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert r.stdout.count("\n") == 1
    assert "Traceback" not in r.stderr and "BrokenPipe" not in r.stderr, r.stderr


def test_a_bad_zenoh_put_value_is_one_line(tmp_path: Path) -> None:
    r = subprocess.run(
        [str(ROOT / ".venv/bin/zenoh"), "--mode", "peer", "--cfg",
         "scouting/multicast/enabled:false", "--listen", "tcp/127.0.0.1:0", "put", "--encoder",
         "msgpack", "-k", "soccer/field0/robot/b1/goal", "-v", '{"x_m": "far", "y_m": 1}'],
        cwd=tmp_path, capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert r.returncode != 0
    assert "Traceback" not in r.stderr, r.stderr
    assert "x_m: must be a number" in r.stderr, r.stderr
