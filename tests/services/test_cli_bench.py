"""``pfoa-soccer bench paper`` and ``pfoa-soccer bench dynamic``: short smoke runs."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from services.cli import main
from sim.bench.paper import PAPER_TABLE2

PAPER_COLUMNS = (
    "time s",
    "speed m/s",
    "sharp turns",
    "min clear m",
    "arrived",
    "collisions",
    "mean CV",
    "path m",
    "T/T*",
    "L/L*",
    "angle/L rad/m",
    "paper time s",
    "paper speed",
    "paper sharp",
    "paper clear m",
)


def _header(md: str) -> list[str]:
    line = next(ln for ln in md.splitlines() if ln.startswith("| scenario |"))
    return [c.strip() for c in line.strip("|").split("|")]


def test_bench_paper_one_seed_writes_table_and_figures(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "paper"
    rc = main(
        [
            "bench",
            "paper",
            "--out",
            str(out),
            "--seeds",
            "1",
            "--scenarios",
            "paper-arena-2",
            "kb-corridor",
            "--methods",
            "pfoa-paper",
            "bug",
            "--no-progress",
        ]
    )
    assert rc == 0
    md = (out / "table.md").read_text()
    header = _header(md)
    for col in PAPER_COLUMNS:
        assert col in header, col
    assert "Table 2 side by side" in md and "Targets" in md
    doc = json.loads((out / "table.json").read_text())
    rows = {(r["scenario"], r["method"]): r for r in doc["rows"]}
    assert set(rows) == {
        (s, m) for s in ("paper-arena-2", "kb-corridor") for m in ("pfoa-paper", "bug")
    }
    for r in rows.values():
        assert r["runs"] == 1 and r["seeds"] == [0]
        for key in ("success", "time_s", "sharp_turns", "min_clearance_m", "t_over_tstar"):
            assert set(r["ours"][key]) == {"mean", "sd", "n"}
    paper = PAPER_TABLE2[("bug", "paper-arena-2")]
    assert rows[("paper-arena-2", "bug")]["paper"]["sharp_turns"] == paper.sharp_turns
    assert rows[("kb-corridor", "pfoa-paper")]["paper"] is None
    assert len(doc["episodes"]) == 4 and doc["meta"]["seeds"] == "0..0"
    assert doc["meta"]["commit"]
    for name in (
        "fig6_pfoa_paper_trajectories.png",
        "fig11_bug_trajectories.png",
        "kb_trajectories.png",
        "fig7_heading_error.png",
        "fig8_forces.png",
        "fig9_cv_histograms.png",
    ):
        assert (out / name).read_bytes()[:4] == b"\x89PNG", name
    assert "episodes in" in capsys.readouterr().out


def test_bench_dynamic_two_episodes_then_resume_and_table_only(tmp_path: Path) -> None:
    out = tmp_path / "dyn"
    base = ["bench", "dynamic", "--out", str(out), "--movers", "0,2", "--navigated", "2"]
    args = [*base, "--episodes", "2", "--methods", "apf", "--no-progress", "--jobs", "2"]
    args += ["--time-limit", "20"]
    assert main(args) == 0
    lines = (out / "episodes.jsonl").read_text().splitlines()
    recs = [json.loads(ln) for ln in lines]
    assert sorted((r["k_movers"], r["episode"]) for r in recs) == [(0, 0), (0, 1), (2, 0), (2, 1)]
    assert all(r["method"] == "apf" and len(r["robots"]) == 2 for r in recs)
    assert all(r["time_limit_s"] == 20.0 and r["end_time_s"] <= 20.0 for r in recs)
    md = (out / "table.md").read_text()
    for col in ("success", "95 % CI", "collisions/run", "fouls (nav)", "fouls (movers)", "T/T*"):
        assert col in md
    doc = json.loads((out / "table.json").read_text())
    assert [(r["method"], r["k_movers"], r["episodes"]) for r in doc["rows"]] == [
        ("apf", 0, 2),
        ("apf", 2, 2),
    ]
    assert (out / "success_vs_k.png").read_bytes()[:4] == b"\x89PNG"
    # --resume runs only what is missing: nothing new here
    before = (out / "episodes.jsonl").read_text()
    assert main([*args, "--resume"]) == 0
    assert sorted((out / "episodes.jsonl").read_text().splitlines()) == sorted(before.splitlines())
    assert json.loads((out / "table.json").read_text())["meta"]["wall_s_this_call"] == 0.0
    # --table-only rebuilds from the file
    (out / "table.md").unlink()
    assert main([*base, "--table-only", "--methods", "apf"]) == 0
    assert _body((out / "table.md").read_text()) == _body(md)


def _body(md: str) -> list[str]:
    """The table without the lines that change from call to call (HEAD may move: others
    commit in the same checkout)."""
    return [
        ln for ln in md.splitlines() if not ln.startswith(("- commit", "- date_utc", "- wall_s"))
    ]


def test_bench_dynamic_table_only_without_episodes_fails(tmp_path: Path) -> None:
    assert main(["bench", "dynamic", "--out", str(tmp_path), "--table-only"]) == 2


def test_bench_dynamic_rejects_a_zero_time_limit(tmp_path: Path) -> None:
    assert main(["bench", "dynamic", "--out", str(tmp_path), "--time-limit", "0"]) == 2


@pytest.mark.parametrize("movers", ["a,b", "-1", ""])
def test_bench_dynamic_rejects_bad_mover_counts(tmp_path: Path, movers: str) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["bench", "dynamic", "--out", str(tmp_path), "--movers", movers])
    assert exc.value.code == 2


def test_bench_without_a_benchmark_prints_help(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench"]) == 2
    assert "paper" in capsys.readouterr().out


def test_paper_bench_compares_both_hybrid_astars_by_default() -> None:
    """The paper bench adds hybrid A* on its own grid (the sensors PFOA has); the dynamic one,
    with no static obstacles to know, keeps one hybrid A*."""
    from services.cli import build_parser

    parser = build_parser()
    paper = parser.parse_args(["bench", "paper", "--out", "x"]).methods
    dynamic = parser.parse_args(["bench", "dynamic", "--out", "x"]).methods
    # both PFOAs: the paper's method (Table 2's rows) and the navigator
    assert paper == ["pfoa-paper", "pfoa", "bug", "hybrid-astar", "hybrid-astar-sensed", "apf"]
    assert dynamic == ["pfoa", "pfoa-paper", "bug", "hybrid-astar", "apf"]


def test_bench_generalize_smoke_then_table_only_of_a_partial_run(tmp_path: Path) -> None:
    out = tmp_path / "gen"
    args = ["bench", "generalize", "--out", str(out), "--no-progress"]
    rc = main(
        [*args, "--layouts", "2", "--families", "trap", "wall-doors", "--methods", "pfoa", "bug"]
    )
    assert rc == 0
    doc = json.loads((out / "table.json").read_text())
    assert doc["benchmark"] == "generalize" and doc["meta"]["layouts_per_family"] == 2
    eps = doc["episodes"]
    assert len(eps) == 2 * 2 * 2  # layouts x families x methods
    # the same layouts for every method: one L* per (family, layout)
    for fam in ("trap", "wall-doors"):
        for i in (0, 1):
            ls = {e["l_star_m"] for e in eps if e["family"] == fam and e["layout"] == i}
            assert len(ls) == 1
    rows = {(r["family"], r["method"]): r for r in doc["rows"]}
    assert set(rows) == {(f, m) for f in ("trap", "wall-doors", "all") for m in ("pfoa", "bug")}
    for r in rows.values():
        lo, hi = r["success_ci95"]
        assert 0.0 <= lo <= r["success"] <= hi <= 1.0
        assert r["runs"] == (4 if r["family"] == "all" else 2)
    md = (out / "table.md").read_text()
    assert "| family | method | success | 95 % CI |" in md and "stuck s/run" in md
    assert (out / "trap.png").stat().st_size > 0 and (out / "wall-doors.png").stat().st_size > 0
    # cut the run short: layout 1 of one (family, method) missing → scored on layout 0 only
    lines = (out / "episodes.jsonl").read_text().splitlines()
    recs = [json.loads(ln) for ln in lines]
    keep = [
        ln
        for ln, r in zip(lines, recs, strict=True)
        if not (r["family"] == "trap" and r["layout"] == 1 and r["method"] == "bug")
    ]
    (out / "episodes.jsonl").write_text("\n".join(keep) + "\n")
    assert main([*args, "--table-only", "--no-figures"]) == 0
    doc = json.loads((out / "table.json").read_text())
    assert doc["meta"]["layouts_per_family"] == 1 and len(doc["episodes"]) == 4


def test_generalize_methods_come_from_the_registry() -> None:
    from pfoa.registry import planner_names
    from sim.bench.generalize import OPT_IN_METHODS, default_methods

    meths = default_methods()
    assert "pfoa" in meths and "pfoa-paper" in meths  # the navigator and the paper's method
    assert "bug" in meths and "hybrid-astar-sensed" in meths
    assert "hybrid-astar" not in meths  # it is handed the scene's map
    assert "pfoa-route" not in meths  # another name of the navigator: opt-in
    assert set(meths) == set(planner_names()) - {"hybrid-astar"} - OPT_IN_METHODS


def test_bench_generalize_resume_keeps_complete_layouts_and_runs_the_rest(tmp_path: Path) -> None:
    out = tmp_path / "gen"
    base = ["bench", "generalize", "--out", str(out), "--no-progress", "--no-figures"]
    base += ["--families", "corridor", "--methods", "apf", "bug"]
    assert main([*base, "--layouts", "1"]) == 0
    recs = [json.loads(ln) for ln in (out / "episodes.jsonl").read_text().splitlines()]
    assert {(r["layout"], r["method"]) for r in recs} == {(0, "apf"), (0, "bug")}
    assert all(r["early_end"] is True for r in recs)
    # mark the kept records: a resumed run must carry them over, not run them again
    for r in recs:
        r["cpu_s"] = 12345.0
    (out / "episodes.jsonl").write_text("".join(json.dumps(r) + "\n" for r in recs))
    assert main([*base, "--layouts", "2", "--resume"]) == 0
    eps = json.loads((out / "table.json").read_text())["episodes"]
    assert len(eps) == 4 and {e["layout"] for e in eps} == {0, 1}
    assert [e["cpu_s"] == 12345.0 for e in eps if e["layout"] == 0] == [True, True]
    assert all(e["cpu_s"] != 12345.0 for e in eps if e["layout"] == 1)
    # a layout missing one method is run again; records of another noise setting are not kept
    lines = (out / "episodes.jsonl").read_text().splitlines()
    cut = [ln for ln in lines if not ('"layout": 1' in ln and '"method": "bug"' in ln)]
    (out / "episodes.jsonl").write_text("\n".join(cut) + "\n")
    assert main([*base, "--layouts", "2", "--resume"]) == 0
    eps = json.loads((out / "table.json").read_text())["episodes"]
    assert sorted((e["layout"], e["method"]) for e in eps) == [
        (0, "apf"),
        (0, "bug"),
        (1, "apf"),
        (1, "bug"),
    ]
    assert all(e["cpu_s"] != 12345.0 for e in eps if e["layout"] == 1)
    assert main([*base, "--layouts", "1", "--resume", "--noise"]) == 0
    eps = json.loads((out / "table.json").read_text())["episodes"]
    assert len(eps) == 2 and all(e["noise"] is True and e["cpu_s"] != 12345.0 for e in eps)
