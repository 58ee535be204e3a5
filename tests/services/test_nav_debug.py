"""``robot/{id}/nav/debug``: built from the planner's own grid and histogram, published only
while someone subscribes."""

from __future__ import annotations

import base64
import math
import threading
import time
from typing import Any

import numpy as np
import zenoh

import schemas
from pfoa import make_planner
from services.nav_debug import NavDebugPublisher, debug_message
from tests.services.helpers import wait_until


def _planner_with_a_wall() -> tuple[object, object]:
    planner = make_planner("pfoa")
    ranges = np.full(9, math.inf)
    ranges[0] = 0.3  # something 0.3 m ahead (sensor 0 looks along +x at yaw 0)
    cmd = None
    for _ in range(5):
        cmd = planner.step(ranges, (1.0, 1.0, 0.0), (5.0, 1.0), 0.05)
    return planner, cmd


def test_debug_message_is_the_planners_grid_and_histogram() -> None:
    planner, cmd = _planner_with_a_wall()
    msg = debug_message(
        planner, "pfoa", "b1", 4, 0.25, (1.0, 1.0, 0.0), (5.0, 1.0), "force", cmd.diagnostics
    )
    schemas.encode("nav_debug", msg)  # valid
    grid = planner.grid  # type: ignore[attr-defined]
    g = msg["grid"]
    w = g["window_cells"]
    u8 = np.frombuffer(base64.b64decode(g["cv_u8"]), dtype=np.uint8).reshape(w, w)
    assert np.array_equal(u8 > 0, grid.cv > g["cv_max"] / 510)  # the same cells, to a byte
    assert np.allclose(u8 * g["cv_max"] / 255, grid.cv, atol=g["cv_max"] / 510 + 1e-9)
    cs = g["cell_size_m"]
    ox, oy = g["origin_m"]
    # the hit cells lie ahead of the robot, about 0.3 m + its radius from its centre
    r = planner.robot.radius_m  # type: ignore[attr-defined]
    hits = np.argwhere(u8 > 0)
    assert len(hits) > 0
    for i, j in hits:
        x, y = ox + (i + 0.5) * cs, oy + (j + 0.5) * cs
        assert x > 1.0 and abs(math.hypot(x - 1.0, y - 1.0) - (0.3 + r)) < 2 * cs
    hist = msg["histogram"]
    assert len(hist["values"]) == round(360 / hist["sector_width_deg"])
    assert hist["values"][0] == max(hist["values"]) > 0  # the obstacle is at body angle 0
    assert msg["route"] is None  # PFOA plans no route


def test_published_only_while_someone_subscribes(client_session: zenoh.Session) -> None:
    planner, cmd = _planner_with_a_wall()
    pub = NavDebugPublisher(
        client_session, "field0", "b1", min_interval_s=0.1, min_wall_interval_s=0.0
    )
    built: list[float] = []

    def at(t: float) -> tuple[float, Any]:
        def build() -> dict[str, Any]:
            built.append(t)
            return debug_message(
                planner, "pfoa", "b1", 0, t, (1.0, 1.0, 0.0), (5.0, 1.0), "force", cmd.diagnostics
            )

        return t, build

    assert not pub.maybe_publish(*at(0.0))  # nobody looks
    got: list[dict[str, object]] = []
    lock = threading.Lock()

    def on_sample(s: zenoh.Sample) -> None:
        with lock:
            got.append(schemas.decode("nav_debug", s.payload.to_bytes()))

    sub = client_session.declare_subscriber("soccer/field0/robot/b1/nav/debug", on_sample)
    try:
        assert wait_until(lambda: pub._heard.matching, 5.0)  # what maybe_publish reads
        assert pub.maybe_publish(*at(0.0))
        # within the interval: skipped; after it: published
        assert not pub.maybe_publish(*at(0.05))
        assert pub.maybe_publish(*at(0.1))
        assert wait_until(lambda: len(got) == 2, 5.0)
    finally:
        sub.undeclare()
    assert wait_until(lambda: not pub._heard.matching, 5.0)
    assert not pub.maybe_publish(*at(10.0))
    time.sleep(0.2)
    assert len(got) == 2
    assert built == [0.0, 0.1]  # built only when published
    pub.close()
