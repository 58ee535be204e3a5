"""A disc's centre fitted to the IR hits on its rim (a peer's, a tracked moving obstacle's).

Shared by the peer stage (:mod:`pfoa.peer_stage`: a near peer's disc fixed by the rays) and the
moving-obstacle tracker (:mod:`pfoa.movers`: a track's centre from several hits of one step).
"""

from __future__ import annotations

from collections.abc import Sequence
from math import hypot

__all__ = ["Disc", "fit_disc"]

Disc = tuple[float, float, float, float, float]


def fit_disc(disc: Disc, hits: Sequence[tuple[float, float, bool]], gate_m: float) -> Disc:
    """A disc (x, y, vx, vy, r) moved so that its rim passes through the IR hits near it.

    A hit h whose residual e = r − |c − h| (c the disc's centre; e > 0: the disc reaches past
    the hit) is within ±``gate_m`` is taken as a point of the rim.  With n̂ = (c − h)/|c − h|
    per hit, one Gauss–Newton step of the fixed-radius fit min Σ(r − |c + δ − h|)² moves c by
    δ = (Σ n̂n̂ᵀ + λI)⁻¹ Σ e·n̂ (λ = 10⁻³, so that a single hit moves c along its own n̂ only).
    A hit flagged True (a reading at the sensor's minimum range: "this near or nearer") may
    only bring the disc closer: inside the disc (e > 0) it is left out.  No hit near it: the
    disc unchanged."""
    qx, qy, vx, vy, qr = disc
    a11 = a12 = a22 = b1 = b2 = 0.0
    for hx, hy, clamped in hits:
        ex, ey = qx - hx, qy - hy
        dist = hypot(ex, ey)
        e = qr - dist
        # (a clamped hit inside the disc agrees with it: it neither pushes nor holds it)
        if abs(e) > gate_m or dist <= 1e-9 or (clamped and e > 0.0):
            continue
        nx, ny = ex / dist, ey / dist
        a11, a12, a22 = a11 + nx * nx, a12 + nx * ny, a22 + ny * ny
        b1, b2 = b1 + e * nx, b2 + e * ny
    if a11 + a22 <= 0.0:
        return disc
    a11, a22 = a11 + 1e-3, a22 + 1e-3
    det = a11 * a22 - a12 * a12
    return (qx + (a22 * b1 - a12 * b2) / det, qy + (a11 * b2 - a12 * b1) / det, vx, vy, qr)
