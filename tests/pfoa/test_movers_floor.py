"""pfoa.movers: a floor-bound hit corrects its track across the ray only (hand-computed)."""

from __future__ import annotations

import numpy as np
import pytest

from pfoa.movers import MoverParams, MoverTracker, _FilterTrack

U1 = np.array([1.0 + 0.0j])  # one ray, along +x


def _track(t_s: float, x: float, y: float, vx: float, vy: float, p: MoverParams) -> _FilterTrack:
    """A filter track last fed at ``t_s`` at (x, y) with velocity (vx, vy) and covariance
    diag(0.01, 0.01, 0.09, 0.09) (born then)."""
    tr = _FilterTrack(t_s, [(x, y, 1.0, 0.0)], p)
    tr.vx_mps, tr.vy_mps = vx, vy
    # fmt: off
    tr.cov = (
        0.01, 0.0, 0.0, 0.0,
        0.0, 0.01, 0.0, 0.0,
        0.0, 0.0, 0.09, 0.0,
        0.0, 0.0, 0.0, 0.09,
    )
    # fmt: on
    return tr


@pytest.mark.parametrize("lateral", [True, False])
def test_a_floor_bound_hit_corrects_across_its_ray_only_by_hand(lateral: bool) -> None:
    """Robot at (0, 0), R = 0.2 m, one ray along +x (sensor at (0.2, 0)), d_min = 0.10 m,
    r = 0.2 m, q = 0.05 m²/s³, σ_t = 0.2 m.  A track at rest at (0.45, 0.02) (P = diag(0.01,
    0.01, 0.09, 0.09)) at t = 0; at t = 0.1 s the ray reads d_min: s_pred = 0.25 < 0.3, the
    centre takes the prediction's depth, (0.45, 0).  Predict (dt = 0.1): P₀₀ = P₁₁ = 0.01 +
    0.1·0.009 + 0.05·0.001/3 = 0.010916667, P₁₃ = 0.009 + 0.00025 = 0.00925.  Across the ray
    (m̂ = (0, 1)): S = 0.010916667 + 0.04, e = 0 − 0.02, y = 0.02 + (P₁₁/S)·e = 0.015711948,
    v_y = (P₁₃/S)·e = −0.003633388; x = 0.45 and P₀₀ as predicted (the depth was no
    measurement).  As any hit (``floor_lateral`` off) the rim update along n̂ ≈ (0.995, 0.0995)
    shrinks P₀₀ below 0.005."""
    p = MoverParams(floor_lateral=lateral)
    tr = MoverTracker(p, 0.2, 2.0, 0.10)
    track = _track(0.0, 0.45, 0.02, 0.0, 0.0, p)
    tr._tracks = [track]
    tr.update(0.1, np.array([0.10]), 0.0, 0.0, U1)
    assert tr._tracks == [track]
    p00 = 0.01 + 0.1 * 0.009 + 0.05 * 0.001 / 3.0
    if lateral:
        s = p00 + 0.04
        assert track.x_m == pytest.approx(0.45, abs=1e-12)
        assert track.y_m == pytest.approx(0.02 - 0.02 * p00 / s, abs=1e-12)
        assert track.y_m == pytest.approx(0.015711948, abs=1e-9)
        assert track.vx_mps == pytest.approx(0.0, abs=1e-12)
        assert track.vy_mps == pytest.approx(-0.003633388, abs=1e-9)
        assert track.cov[0] == pytest.approx(p00, abs=1e-12)
        assert track.cov[5] == pytest.approx(p00 - p00 * p00 / s, abs=1e-12)
    else:
        assert track.cov[0] < 0.005
