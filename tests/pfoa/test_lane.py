"""The lane's unseen-wall cap (pfoa.lane, docs/paper-notes.md P17) and the grid's record of the
rays' passes, by hand."""

from __future__ import annotations

import math

import numpy as np

from pfoa import PFOAParams
from pfoa.grid import CertaintyGrid
from pfoa.lane import LaneCap
from pfoa.mapping import GridMapper
from pfoa.stopping import stopping_speed

# the robot at the centre of world cell (0, 0), driving along +x at 0.6 m/s: a cell (i, j) is
# then s = 0.1·i ahead and l = 0.1·j across; window storage index (i + 32, j + 32)
X = Y = 0.05
V, DT, A = 0.6, 0.05, 3.0


def _grid() -> CertaintyGrid:
    g = CertaintyGrid(0.1, 64, 1.0)
    g.recenter(X, Y)
    return g


def _hold(g: CertaintyGrid, cells: list[tuple[int, int]]) -> None:
    for i, j in cells:
        g.cv[i + 32, j + 32] = 1.0


def _cap(g: CertaintyGrid) -> LaneCap:
    # lane half width w = 0.2 + 0.05; the continuation: 0.5 m = 5 cell steps; floor 0.4 m/s
    return LaneCap(g, 0.2, 0.05, 0.5, 0.4, A, 0.1)


def test_a_held_wall_ends_unseen_continuation_in_the_lane_caps_the_speed_by_hand() -> None:
    """A wall along the travel, 0.1 m to the right, held from 0.8 to 1.2 m ahead, the cells
    before it never passed by a ray.  Its near end (8, −1) floods 5 steps through the unknown
    cells: along its own row to i = 3 (s 0.3, l −0.1): Δ = 0.3 − √(0.25² − 0.1²) = 0.070871;
    the row l = 0 only to i = 4 (Δ = 0.4 − 0.25), l = −0.2 to i = 4 (0.4 − 0.15).  The cap is
    the speed that stops in Δ: c·dt + c²/2a = Δ."""
    g = _grid()
    _hold(g, [(i, -1) for i in range(8, 13)])
    delta = 0.3 - math.sqrt(0.25**2 - 0.1**2)
    c = A * (math.sqrt(DT * DT + 2.0 * delta / A) - DT)
    assert math.isclose(c, 0.519124, abs_tol=1e-6)
    assert math.isclose(_cap(g).limit(X, Y, V, 0.0, DT), c, rel_tol=1e-12)
    # driving the other way the wall is behind: no cap
    assert _cap(g).limit(X, Y, -V, 0.0, DT) == math.inf


def test_cells_a_ray_has_passed_are_known_free_and_cut_the_continuation() -> None:
    """The same wall with its own row passed by a ray just before its end (i = 5..7): the flood
    goes round through l = 0 and l = −0.2, to i = 4 at best: Δ = 0.4 − 0.25 = 0.15, whose
    stopping speed 0.8105 m/s is above 0.6 — the cap does not bind."""
    g = _grid()
    _hold(g, [(i, -1) for i in range(8, 13)])
    for i in (5, 6, 7):
        g.seen[i + 32, -1 + 32] = 0.0
    cap = _cap(g).limit(X, Y, V, 0.0, DT)
    assert math.isclose(cap, stopping_speed(0.15, A, DT), rel_tol=1e-9)
    assert math.isclose(cap, 0.810469, abs_tol=1e-6)
    assert cap > V


def test_the_cap_never_goes_below_its_floor_and_needs_a_wall_end() -> None:
    """Nothing held, or lone hits: no cap.  A wall across the lane 0.8 m ahead (cells j = −6..6
    at i = 8): inside the lane every cell has held neighbours on both sides, no end, no cap.
    The wall along the travel 0.4 m nearer: its continuation reaches the body (Δ ≤ 0), the
    floor."""
    g = _grid()
    assert _cap(g).limit(X, Y, V, 0.0, DT) == math.inf
    _hold(g, [(5, -1), (6, 1)])  # lone hits (fewer than two held cells round each): no wall
    assert _cap(g).limit(X, Y, V, 0.0, DT) == math.inf
    g = _grid()
    _hold(g, [(8, j) for j in range(-6, 7)])
    assert _cap(g).limit(X, Y, V, 0.0, DT) == math.inf
    g = _grid()
    _hold(g, [(i, -1) for i in range(4, 9)])
    assert _cap(g).limit(X, Y, V, 0.0, DT) == 0.4
    # already at or below the floor: left as it is
    assert _cap(g).limit(X, Y, 0.4, 0.0, DT) == math.inf


def test_the_mapper_records_the_cells_a_ray_passes_only_with_the_cap() -> None:
    """A ray along +x from a robot at (0.05, 0.05) reading 0.5 m (its hit at x = 0.05 + 0.2 +
    0.5 = 0.75, cell 7): its samples from the sensor (x = 0.25) half a cell apart, x = 0.30 …
    0.60 (t < d − cell), pass cells 3–6 of row 0, which are stamped with the time; the body's
    cells 0–2 and the hit cell on are not.  Without the cap (and in paper mode) nothing is."""
    for on, expect in ((True, True), (False, False)):
        p = PFOAParams.navigator({"motion.lane_cap": on})
        g = CertaintyGrid(p.grid.cell_size_m, p.grid.window_cells, p.grid.cv_max)
        m = GridMapper(p, g)
        n = p.robot.n_ir
        ranges = np.full(n, math.inf)
        ranges[0] = 0.5
        u = np.exp(1j * np.asarray(p.robot.ir_angles_rad))
        m.update(ranges, X, Y, u, 0.05, 1.5)
        row = g.seen[32:42, 32]
        if expect:
            assert row[3:7].tolist() == [1.5] * 4
            assert (row[:3] == -math.inf).all() and (row[7:] == -math.inf).all()
            assert g.cv[39, 32] > 0.0  # the hit
        else:
            assert (g.seen == -math.inf).all()
    paper = PFOAParams.paper_mode({"motion.lane_cap": True})
    assert not GridMapper(paper, CertaintyGrid(0.1, 64, 1.0)).marking
