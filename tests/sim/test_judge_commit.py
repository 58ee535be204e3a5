"""benchmarks/judge_commit.sh: bad input stops with a message before anything is exported."""

from __future__ import annotations

import subprocess
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "judge_commit.sh"


def _run(tmp_path: Path, *args: str) -> subprocess.CompletedProcess[str]:
    env = {"PATH": "/usr/bin:/bin", "SNAP_ROOT": str(tmp_path)}
    return subprocess.run(
        ["bash", str(SCRIPT), *args], capture_output=True, text=True, env=env, timeout=60
    )


def test_an_unknown_suite_or_commit_is_refused_before_any_snapshot(tmp_path: Path) -> None:
    out = tmp_path / "out"
    res = _run(tmp_path, "HEAD", str(out), "movers", "nope")
    assert res.returncode == 2 and "unknown suite 'nope'" in res.stderr
    res = _run(tmp_path, "no-such-commit-1234", str(out), "movers")
    assert res.returncode == 2 and "'no-such-commit-1234' is not a commit" in res.stderr
    res = _run(tmp_path, "HEAD", str(out))
    assert res.returncode == 2 and res.stderr.startswith("usage:")
    assert not out.exists() and list(tmp_path.iterdir()) == []  # nothing exported, nothing run
