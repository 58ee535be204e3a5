"""``pfoa-soccer referee`` arguments: serve is the default; goals from a scenario or --goal."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from services.cli import build_parser
from services.commands.referee import build_config
from services.transport import make_config
from sim.scenarios import load_scenario


def _config(argv: list[str]):  # type: ignore[no-untyped-def]
    args = build_parser().parse_args(argv)
    assert args.func.__name__ == "_serve"
    return build_config(args)


@pytest.mark.parametrize("serve", [[], ["serve"]])
def test_serve_is_the_default_and_takes_endpoints(serve: list[str], tmp_path: Path) -> None:
    db = tmp_path / "r.sqlite"
    cfg = _config(
        [
            "referee",
            *serve,
            "--connect",
            "tcp/127.0.0.1:7999",
            "--field",
            "f2",
            "--match-id",
            "m7",
            "--db",
            str(db),
            "--goal",
            "b1=1.5,-2",
            "--tolerance",
            "0.2",
            "--max-runtime",
            "3",
        ]
    )
    assert cfg.match_id == "m7"
    assert cfg.field == "f2"
    assert cfg.db_path == db
    assert cfg.zenoh.connect == ("tcp/127.0.0.1:7999",)
    # the referee's session is built like every service's: a peer of a loopback router listens
    # on loopback only
    assert json.loads(make_config(cfg.zenoh).get_json("listen/endpoints")) == ["tcp/127.0.0.1:0"]
    assert dict(cfg.goals) == {"b1": (1.5, -2.0)}
    assert cfg.rules.arrival_tolerance_m == 0.2
    assert cfg.rules.crash_speed_mps == 1.5
    assert cfg.max_runtime_s == 3.0


def test_goals_and_teams_from_a_scenario() -> None:
    sc = load_scenario("soccer-2")
    cfg = _config(["referee", "serve", "--scenario", "soccer-2", "--match-id", "m"])
    navigated = {r.id: r for r in sc.robots if r.goal is not None and r.mover is None}
    assert navigated  # the built-in has robots with goals
    assert dict(cfg.goals) == {rid: tuple(r.goal) for rid, r in navigated.items()}
    assert cfg.scenario == sc.name
    assert cfg.rules.arrival_tolerance_m == sc.arrival_tolerance_m
    assert dict(cfg.teams) == {r.id: r.team for r in sc.robots if r.team != "none"}
    # --goals is the same option; --goal overrides one robot's goal
    rid = next(iter(navigated))
    cfg2 = _config(["referee", "--goals", "soccer-2", "--goal", f"{rid}=0,0", "--match-id", "m"])
    assert cfg2.goals[rid] == (0.0, 0.0)


def test_default_match_id_names_the_field() -> None:
    cfg = _config(["referee", "--field", "abc"])
    assert cfg.match_id.startswith("abc-")
    with pytest.raises(SystemExit):
        _config(["referee", "--goal", "b1:1,2"])


def test_config_refuses_ids_outside_the_key_space() -> None:
    from services.referee.service import RefereeConfig

    for bad in ("a/b", "M1", "x*", ""):
        with pytest.raises(ValueError, match="match_id"):
            RefereeConfig(match_id=bad)
    with pytest.raises(ValueError, match="field"):
        RefereeConfig(match_id="m", field="f/0")


def test_unusable_database_exits_nonzero(tmp_path: Path) -> None:
    from services.referee.service import RefereeConfig, main

    cfg = RefereeConfig(match_id="m", db_path=tmp_path, print_scoreboard=False)  # a directory
    assert main(cfg) == 1
