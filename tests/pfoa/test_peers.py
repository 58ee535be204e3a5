"""pfoa.peers: estimates to peers, staleness, and the cells and hits a peer's body explains."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import pfoa
from pfoa.peers import (
    Peer,
    PeerParams,
    body_cells,
    explained_points,
    peer_from_estimate,
    planner_peer_params,
    position_sigma_m,
    usable,
)

P = PeerParams()  # max age 0.5 s, σ ≤ 0.25 m, mask margin 0.1 m


def test_exported_from_pfoa() -> None:
    assert pfoa.Peer is Peer and pfoa.PeerParams is PeerParams
    assert Peer(1.0, 2.0, 0.0, 0.0, 0.2, 0.0) == Peer(1.0, 2.0, 0.0, 0.0, 0.2, 0.0, "")


# ---------------------------------------------------------------------------- by hand


def test_age_extrapolates_and_stale_is_ignored() -> None:
    """A 0.2 s old pose of a peer at (3.2, 0) moving −x at 1 m/s is at (3.0, 0) now; older
    than max_age_s (0.5 s): not used (no explained points either)."""
    aged = Peer(3.2, 0.0, -1.0, 0.0, 0.2, 0.2)
    assert (aged.x_now_m, aged.y_now_m) == pytest.approx((3.0, 0.0))
    assert usable(aged, P)
    stale = Peer(3.0, 0.0, -1.0, 0.0, 0.2, 0.6)
    assert not usable(stale, P)
    assert not explained_points(np.array([3.0]), np.array([0.0]), [stale], P).any()
    assert not usable(Peer(math.nan, 0.0, 0.0, 0.0, 0.2, 0.0), P)


def test_sigma_and_peer_from_estimate() -> None:
    """cov diag(0.04, 0.01, ·) → σ = 0.2 m; with off-diagonal 0.012 on diag(0.025, 0.025): the
    eigenvalues are 0.025 ± 0.012, σ = √0.037."""
    assert position_sigma_m([0.04, 0, 0, 0, 0.01, 0, 0, 0, 1.0]) == pytest.approx(0.2)
    cov = [0.025, 0.012, 0, 0.012, 0.025, 0, 0, 0, 0]
    assert position_sigma_m(cov) == pytest.approx(math.sqrt(0.037))
    ok = [0.01, 0, 0, 0, 0.01, 0, 0, 0, 0.0]
    p = peer_from_estimate(1.0, 2.0, 0.5, 0.0, ok, 10.0, 10.25, 0.2, P, "b3")
    assert p == Peer(1.0, 2.0, 0.5, 0.0, 0.2, 0.25, "b3")
    assert peer_from_estimate(1.0, 2.0, 0.5, 0.0, ok, 10.0, 10.6, 0.2, P) is None  # stale
    ahead = peer_from_estimate(1.0, 2.0, 0.5, 0.0, ok, 10.1, 10.0, 0.2, P)  # overtook ours
    assert ahead is not None and ahead.age_s == 0.0
    assert peer_from_estimate(1.0, 2.0, 0.5, 0.0, ok, 10.6, 10.0, 0.2, P) is None  # clock off
    vague = [0.09, 0, 0, 0, 0.01, 0, 0, 0, 0.0]  # σ = 0.3 m > 0.25 m
    assert peer_from_estimate(1.0, 2.0, 0.5, 0.0, vague, 10.0, 10.0, 0.2, P) is None
    bad = [math.nan] * 9
    assert peer_from_estimate(1.0, 2.0, 0.5, 0.0, bad, 10.0, 10.0, 0.2, P) is None


def test_explained_points_and_body_cells_by_hand() -> None:
    """A peer at (0.25, 0.25), r = 0.2 m, margin 0.1 m: the disc of radius 0.3 m.  Hits at
    0.29 m and 0.31 m from it; cells of 0.1 m: the disc spans cells −1..5 on each axis, and
    the corner cell (−1, −1) (nearest point (0, 0), 0.354 m away) is out, (−1, 2) (nearest
    point (0, 0.25), 0.25 m) is in."""
    peer = Peer(0.25, 0.25, 0.0, 0.0, 0.2, 0.0)
    px = np.array([0.25 + 0.29, 0.25 + 0.31, 0.25])
    py = np.array([0.25, 0.25, 0.25 - 0.29])
    assert explained_points(px, py, [peer], P).tolist() == [True, False, True]
    stale = Peer(0.25, 0.25, 0.0, 0.0, 0.2, 1.0)
    assert not explained_points(px, py, [stale], P).any()
    ii, jj = body_cells(peer, 0.1, 0.1)
    cells = set(zip(ii.tolist(), jj.tolist(), strict=True))
    assert (-1, 2) in cells and (2, 2) in cells and (5, 2) in cells
    assert (-1, -1) not in cells and (5, 5) not in cells and (6, 2) not in cells
    assert min(ii) == -1 and max(ii) == 5


# ---------------------------------------------------------------------------- properties

coord = st.floats(-5.0, 5.0, allow_nan=False)
speed = st.floats(-1.5, 1.5, allow_nan=False)
radius = st.floats(0.05, 0.4, allow_nan=False)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(coord, coord, speed, speed), max_size=5), coord, coord)
def test_points_in_cells(
    peers_raw: list[tuple[float, float, float, float]], hx: float, hy: float
) -> None:
    """An explained point lies in one of body_cells."""
    peers = [Peer(x, y, vx, vy, 0.2, 0.0) for x, y, vx, vy in peers_raw]
    hit = explained_points(np.array([hx]), np.array([hy]), peers, P)[0]
    cell = (math.floor(hx / 0.1), math.floor(hy / 0.1))
    in_cells = any(
        cell in set(zip(*(a.tolist() for a in body_cells(p, 0.1, P.mask_margin_m)), strict=True))
        for p in peers
    )
    if hit:
        assert in_cells


def test_planner_peer_params_only_when_enabled() -> None:
    class _Takes:
        def __init__(self, params: PeerParams) -> None:
            self.peer_params = params

    assert planner_peer_params(_Takes(PeerParams())) == PeerParams()
    assert planner_peer_params(_Takes(PeerParams(enabled=False))) is None
    assert planner_peer_params(object()) is None  # an IR-only planner


def test_params_validated() -> None:
    with pytest.raises(ValueError, match="max_age_s"):
        PeerParams(max_age_s=0.0)
    with pytest.raises(ValueError, match="mask_margin_m"):
        PeerParams(mask_margin_m=-1.0)
