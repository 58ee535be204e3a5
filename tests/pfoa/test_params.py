"""PFOAParams' groups: each validates its own fields from their metadata; dotted-key overrides."""

from __future__ import annotations

import dataclasses
import math
import re

import pytest

from pfoa import PFOAParams, RobotParams, make_planner
from pfoa.apf import PotentialFieldParams
from pfoa.baselines.bug import BugParams
from pfoa.baselines.hybrid_astar import HybridAStarParams
from pfoa.fields import CHECKS
from pfoa.movers import MoverParams
from pfoa.orca import OrcaParams
from pfoa.params import (
    ForceParams,
    GridParams,
    HistogramParams,
    MotionParams,
    SteeringParams,
    flat_keys,
    with_overrides,
)
from pfoa.peers import PeerParams
from pfoa.route import RouteParams

GROUPS = (ForceParams, GridParams, HistogramParams, SteeringParams, MotionParams)

# one value each check refuses (what a typo or a sign error would give)
BAD = {
    "positive": [0.0, -1.0, math.inf, math.nan, True],
    "non_negative": [-0.1, math.inf, math.nan],
    "positive_or_inf": [0.0, -1.0],
    "positive_or_none": [0.0, math.inf],
    "fraction": [-0.1, 1.1],
    "share": [0.0, 1.1, math.nan],
    "at_least_one": [0.9, math.inf, math.nan],
    "positive_count": [0, 1.5, True],
    "onset": [1.0, -0.1],
    "count": [-1, 1.5, True],
    "switch": [1, "yes"],
    "any": [math.nan, math.inf, "1"],
}


def test_every_field_of_every_group_has_a_check() -> None:
    for cls in GROUPS:
        for f in dataclasses.fields(cls):
            assert f.metadata.get("check") in CHECKS, f"{cls.__name__}.{f.name}"
    assert set(BAD) == set(CHECKS)


@pytest.mark.parametrize("cls", GROUPS, ids=lambda c: c.__name__)
def test_each_group_rejects_bad_values_by_its_field_metadata(cls: type) -> None:
    cls()  # the defaults are valid
    for f in dataclasses.fields(cls):
        for bad in BAD[f.metadata["check"]]:
            with pytest.raises(ValueError, match=f"{cls.__name__}.{f.name} must be"):
                cls(**{f.name: bad})


# the groups outside PFOAParams' own: every field but a nested group carries its check
OTHER_GROUPS = (
    RouteParams,
    PeerParams,
    OrcaParams,
    MoverParams,
    PotentialFieldParams,
    RobotParams,
    BugParams,
    HybridAStarParams,
)
# fields without a check of their own, each tested where its group checks it
UNCHECKED = {
    (PotentialFieldParams, "att_saturation_m"),  # any value (None: no saturation)
    (RobotParams, "wheel_angles_rad"),  # three finite angles (RobotParams._validate)
}


@pytest.mark.parametrize("cls", OTHER_GROUPS, ids=lambda c: c.__name__)
def test_the_other_groups_check_every_field_by_its_metadata(cls: type) -> None:
    cls()  # the defaults are valid
    for f in dataclasses.fields(cls):
        if dataclasses.is_dataclass(f.default_factory) or (cls, f.name) in UNCHECKED:
            continue  # a nested group (checked by its own class), or see UNCHECKED
        check = f.metadata.get("check")
        assert check in CHECKS, f"{cls.__name__}.{f.name}"
        for bad in BAD[check]:
            with pytest.raises(ValueError, match=f"{cls.__name__}.{f.name} must be"):
                cls(**{f.name: bad})


def test_the_other_groups_errors_are_those_of_the_name_lists_they_replace() -> None:
    """The messages of the finite-and-positive checks are the ones the hand-kept name lists
    gave."""
    cases = [
        (RouteParams, "margin_m", -0.1, "finite and >= 0"),
        (RouteParams, "lookahead_m", 0.0, "finite and > 0"),
        (PeerParams, "max_age_s", math.nan, "finite and > 0"),
        (PeerParams, "mask_margin_m", -1.0, "finite and >= 0"),
        (MoverParams, "memory_s", math.inf, "finite and > 0"),
        (OrcaParams, "lane_guard_m", -0.5, "finite and >= 0"),
        (PotentialFieldParams, "k_att", 0.0, "finite and > 0"),
        (RobotParams, "wheel_base_m", -0.17, "finite and > 0"),
        (BugParams, "safety_margin_m", math.nan, "finite and >= 0"),
        (BugParams, "max_travel_m", math.inf, "finite and > 0"),
        (HybridAStarParams, "grid_decay_tau_s", -1.0, "finite and >= 0"),
        (HybridAStarParams, "sensed_memory_s", 0.0, "finite and > 0"),
    ]
    for cls, name, bad, what in cases:
        want = f"{cls.__name__}.{name} must be {what}, got {bad!r}"
        with pytest.raises(ValueError, match=f"^{re.escape(want)}$"):
            cls(**{name: bad})


def test_the_converted_groups_keep_their_constraints_and_messages() -> None:
    """What field metadata cannot say stays in each group's ``_validate``, message unchanged."""
    cases = [
        (RobotParams, {"wheel_angles_rad": (0.0, 1.0)}, "wheel_angles_rad must hold exactly 3"),
        (RobotParams, {"wheel_angles_rad": (0.0, 1.0, math.nan)}, "wheel_angles_rad must be fin"),
        (RobotParams, {"ir_min_range_m": 2.0}, "needs 0 < ir_min_range_m < ir_max_range_m"),
        (BugParams, {"memory_max_points": 8}, "memory_max_points must be >= 9"),
        (BugParams, {"follow_clearance_m": 0.1}, "follow_clearance_m must exceed safety_margin_m"),
        (HybridAStarParams, {"heading_bins": 3}, "heading_bins must be >= 4"),
        (HybridAStarParams, {"max_turn_bins": 8}, r"max_turn_bins must be in \[0, heading_bins/2"),
        (HybridAStarParams, {"max_expansions": 1}, "max_expansions must be >= 2"),
        (HybridAStarParams, {"grid_window_cells": 1}, "grid_window_cells must be >= 2"),
        (HybridAStarParams, {"coarse_cell_m": 0.04}, "coarse_cell_m must be >= map_cell_m"),
    ]
    for cls, kwargs, what in cases:
        with pytest.raises(ValueError, match=f"^{cls.__name__}.*{what}"):
            cls(**kwargs)


def test_the_converted_groups_replace_and_nest() -> None:
    robot = dataclasses.replace(RobotParams(), radius_m=0.25)
    assert robot.radius_m == 0.25 and robot.n_ir == 9
    bug = dataclasses.replace(BugParams(), robot=robot, retry_after_s=2.0)
    assert (bug.robot, bug.retry_after_s) == (robot, 2.0)
    assert HybridAStarParams().replace(heading_bins=32).heading_bins == 32
    with pytest.raises(ValueError, match=r"^HybridAStarParams\.grid_clear_factor must be"):
        dataclasses.replace(HybridAStarParams(), grid_clear_factor=0.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        robot.radius_m = 0.3  # type: ignore[misc]
    # dotted overrides (a scenario's planner params, --set) reach the robot inside a baseline's
    bug_planner = make_planner("bug", **{"robot.radius_m": 0.25, "max_speed_mps": 0.5})
    bug_params = bug_planner.params  # type: ignore[attr-defined]
    assert (bug_params.robot.radius_m, bug_params.max_speed_mps) == (0.25, 0.5)
    with pytest.raises(ValueError, match=r"planner 'hybrid-astar': RobotParams\.n_ir must be"):
        make_planner("hybrid-astar", **{"robot.n_ir": 0})


def test_constraints_within_and_between_groups() -> None:
    with pytest.raises(ValueError, match="arrival_pose_margin_m"):
        MotionParams(arrival_tolerance_m=0.1, arrival_pose_margin_m=0.1)
    with pytest.raises(ValueError, match="smoothing_sectors"):
        HistogramParams(sector_width_deg=90.0, smoothing_sectors=2)
    with pytest.raises(ValueError, match="block_lookahead_m"):
        PFOAParams(steering=SteeringParams(block_lookahead_m=3.0))
    with pytest.raises(ValueError, match="window_m"):
        PFOAParams(grid=GridParams(window_m=5.0))
    with pytest.raises(ValueError, match=r"PFOAParams\.forces must be a ForceParams"):
        PFOAParams(forces=GridParams())  # type: ignore[arg-type]


def test_the_papers_m_is_a_sector_count() -> None:
    """Eq. 12's M = 2 is the smoothing half-width in sectors (5° each)."""
    h = PFOAParams().histogram
    assert (h.smoothing_sectors, h.sector_width_deg, h.n_sectors) == (2, 5.0, 72)


def test_dotted_keys_replace_leaves_and_keep_the_rest() -> None:
    base = PFOAParams()
    p = with_overrides(base, {"forces.d0_m": 1.2, "grid.time_decay": False})
    assert (p.forces.d0_m, p.grid.time_decay) == (1.2, False)
    assert p.forces.k_rep == base.forces.k_rep and p.motion == base.motion
    assert base.forces.d0_m == 1.5  # frozen: the original is untouched
    assert p.replace(**{"forces.d0_m": 1.5}) == with_overrides(p, {"forces.d0_m": 1.5})
    # a group's own name: a whole instance, or a mapping of its fields
    q = with_overrides(base, {"motion": MotionParams(max_speed_mps=0.4)})
    assert q.motion.max_speed_mps == 0.4
    r = with_overrides(base, {"motion": {"max_speed_mps": 0.4}, "robot.radius_m": 0.25})
    assert (r.motion.max_speed_mps, r.robot.radius_m) == (0.4, 0.25)
    # one rebuild per group: values that only fit together are accepted together
    s = with_overrides(
        base, {"motion.arrival_tolerance_m": 0.04, "motion.arrival_pose_margin_m": 0.02}
    )
    assert s.motion.stop_distance_m == pytest.approx(0.02)


def test_unknown_keys_are_refused_by_name() -> None:
    with pytest.raises(ValueError, match=r"ForceParams has no parameter forces\.d0 \(did you"):
        with_overrides(PFOAParams(), {"forces.d0": 1.0})
    with pytest.raises(ValueError, match="PFOAParams has no parameter force"):
        with_overrides(PFOAParams(), {"force.d0_m": 1.0})
    with pytest.raises(ValueError, match="PFOAParams has no parameter d0_m"):
        with_overrides(PFOAParams(), {"d0_m": 1.0})  # a leaf needs its group
    with pytest.raises(ValueError, match="has no fields"):
        with_overrides(PFOAParams(), {"forces.d0_m.x": 1.0})
    with pytest.raises(ValueError, match=r"ForceParams\.d0_m must be"):
        with_overrides(PFOAParams(), {"forces.d0_m": -1.0})


def test_flat_keys_round_trip() -> None:
    p = PFOAParams.paper_mode()
    keys = flat_keys(p)
    assert keys["forces.d0_m"] == 1.5 and keys["histogram.smoothing_sectors"] == 2
    assert "robot.radius_m" in keys
    assert with_overrides(PFOAParams(), keys) == p


def test_paper_mode_with_dotted_overrides() -> None:
    p = PFOAParams.paper_mode({"forces.att_saturation_m": None, "forces.goal_fade_m": 0.0})
    assert (p.forces.att_saturation_m, p.forces.goal_fade_m) == (None, 0.0)
    assert (p.grid.ray_clearing, p.grid.time_decay, p.forgetting) == (False, False, False)
    assert PFOAParams.paper_mode(robot=RobotParams(radius_m=0.25)).robot.radius_m == 0.25


def test_make_planner_takes_dotted_keys() -> None:
    pl = make_planner("pfoa", paper_mode=True, **{"forces.k_rep": 0.1})
    params = pl.params  # type: ignore[attr-defined]
    assert params.forces.k_rep == 0.1 and not params.grid.time_decay
    with pytest.raises(ValueError, match="planner 'pfoa': ForceParams has no parameter"):
        make_planner("pfoa", **{"forces.kk_rep": 0.1})


def test_mover_min_passes_of_zero_is_refused() -> None:
    """0 passes would make every hit a moving one."""
    with pytest.raises(ValueError, match=r"MoverParams\.min_passes must be an int >= 1"):
        MoverParams(min_passes=0)
