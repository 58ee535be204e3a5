"""The IR ray caster and ray builder as they were before they were made cheaper: every part
computed, nothing skipped.  ``tests/sim/test_sensors.py`` pins the current ``RayCaster.cast``,
``IrModel.rays`` and ``IrModel.true_ranges`` to these, to the bit."""

from __future__ import annotations

import numpy as np

from sim.sensors import IrModel, RayCaster


def _circles(o, d, od, oo, c, r):
    b = od[:, None] - d @ c.T
    cc = (oo[:, None] + (np.einsum("ij,ij->i", c, c) - r * r)[None, :]) - 2.0 * (o @ c.T)
    disc = b * b - cc
    hit = (disc >= 0.0) & (b <= 0.0)
    out = np.where(hit, -b - np.sqrt(np.maximum(disc, 0.0)), np.inf)
    inside = cc < 0.0
    if inside.any():
        out[inside] = 0.0
    return out


def reference_cast(
    caster: RayCaster, origins, directions, max_range_m, robot_xy=None, robot_radius_m=0.0,
    owner=None,
):  # fmt: skip
    c = caster
    k = origins.shape[0]
    best = np.full(k, np.inf)
    o, d = origins, directions
    od = np.einsum("ij,ij->i", o, d)
    oo = np.einsum("ij,ij->i", o, o)
    if c._seg_a.shape[0]:
        e_perp = c._seg_e_perp
        denom = d @ e_perp.T
        t_num = c._seg_axe[None, :] - o @ e_perp.T
        o_x_d = o[:, 0] * d[:, 1] - o[:, 1] * d[:, 0]
        u_num = d @ c._seg_a_rot.T - o_x_d[:, None]
        ok = np.abs(denom) > 1e-12
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = np.where(ok, 1.0 / np.where(ok, denom, 1.0), 0.0)
        t = t_num * inv
        u = u_num * inv
        hit = ok & (t >= 0.0) & (u >= 0.0) & (u <= 1.0)
        best = np.minimum(best, np.where(hit, t, np.inf).min(axis=1))
    if c._circ.shape[0]:
        t = _circles(o, d, od, oo, c._circ[:, 0:2], c._circ[:, 2])
        best = np.minimum(best, t.min(axis=1))
    if c._cap_a.shape[0]:
        po = o[:, None, :] - c._cap_a[None, :, :]
        u = np.clip(np.einsum("kmj,mj->km", po, c._cap_e) / c._cap_ee, 0.0, 1.0)
        q = po - u[..., None] * c._cap_e[None, :, :]
        inside = (q[..., 0] ** 2 + q[..., 1] ** 2 < c._cap_r2[None, :]).any(axis=1)
        best = np.where(inside, 0.0, best)
    if robot_xy is not None and robot_xy.shape[0]:
        r = np.full(robot_xy.shape[0], robot_radius_m)
        t = _circles(o, d, od, oo, robot_xy, r)
        if owner is not None:
            t[np.arange(k), owner] = np.inf
        best = np.minimum(best, t.min(axis=1))
    return np.where(best <= max_range_m, best, np.inf)


def reference_rays(ir: IrModel, xy, yaw):
    n = xy.shape[0]
    bearing = yaw[:, None] + ir._sensor_angles[None, :]
    ox = xy[:, 0:1] + ir.robot.radius_m * np.cos(bearing)
    oy = xy[:, 1:2] + ir.robot.radius_m * np.sin(bearing)
    ang = bearing[:, :, None] + ir._cone[None, None, :]
    c = ir._cone.shape[0]
    origins = np.empty((n, ir._n_ir, c, 2))
    origins[..., 0] = ox[:, :, None]
    origins[..., 1] = oy[:, :, None]
    dirs = np.stack([np.cos(ang), np.sin(ang)], axis=-1)
    owner = np.repeat(np.arange(n), ir._n_ir * c)
    return origins.reshape(-1, 2), dirs.reshape(-1, 2), owner


def reference_true_ranges(ir: IrModel, hits, n_robots):
    c = ir._cone.shape[0]
    return hits.reshape(n_robots, ir._n_ir, c).min(axis=2)
