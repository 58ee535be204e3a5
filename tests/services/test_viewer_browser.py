"""The field console in a real browser (Debian's Chromium, headless, driven by Playwright).

A live lockstep match over Zenoh: the page shows every robot with its id, the referee's score,
the selected robot's planner (``nav/debug``), and a goal put by a click arrives on the robot's
goal key.  The recording of that match opens in the console with play/pause and a time slider,
and ``pfoa-soccer replay`` puts it back on Zenoh where a live console sees it.

``.ci/run`` installs Chromium when it is missing; without it these tests fail (they do not skip).
Screenshots go to the test's folder, and also to ``$PFOA_VIEWER_SHOTS`` when set (docs/figures).
"""

from __future__ import annotations

import os
import shutil
import tempfile
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import zenoh
from playwright import sync_api as playwright_api

import schemas
from services.match import run_match
from services.procs import ServiceProcess, free_port, wait_port
from services.transport import ZenohEndpoints, make_config
from sim.scenarios import load_scenario
from tests.services.helpers import wait_until

CHROMIUM = os.environ.get("PFOA_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
SCENARIO = "soccer-movers"


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    assert Path(CHROMIUM).is_file(), f"{CHROMIUM} missing: apt-get install chromium (.ci/run does)"
    profile = tempfile.mkdtemp(prefix="pfoa-chromium-")
    with playwright_api.sync_playwright() as p:
        ctx = p.chromium.launch_persistent_context(
            profile,
            executable_path=CHROMIUM,
            headless=True,
            args=CHROMIUM_FLAGS,
            viewport={"width": 1360, "height": 820},
        )
        try:
            yield ctx
        finally:
            ctx.close()
            shutil.rmtree(profile, ignore_errors=True)


def _shot(page: Any, path: Path) -> Path:
    page.screenshot(path=str(path))
    assert path.stat().st_size > 20_000  # a drawn page, not a blank one
    extra = os.environ.get("PFOA_VIEWER_SHOTS")
    if extra:
        Path(extra).mkdir(parents=True, exist_ok=True)
        shutil.copy(path, Path(extra) / path.name)
    return path


def _viewer(tmp: Path, name: str, *args: str) -> tuple[ServiceProcess, str]:
    port = free_port()
    proc = ServiceProcess(name, ["view", "--http", f"127.0.0.1:{port}", *args], tmp / "logs")
    proc.start()
    assert wait_port("127.0.0.1", port, 30.0, proc.alive), proc.output()
    return proc, f"http://127.0.0.1:{port}/"


def _robot_on_page(page: Any, rid: str) -> tuple[float, float]:
    xy = page.evaluate(
        """(id) => { const r = fieldConsole.state().robots.find((r) => r.id === id);
                    return fieldConsole.worldToPage(r.x_m, r.y_m); }""",
        rid,
    )
    return float(xy[0]), float(xy[1])


def _click_robot(page: Any, rid: str, tries: int = 10) -> None:
    """Click the robot where the page draws it; it moves (several times real time in lockstep),
    so a click that lands where it just was is tried again."""
    for _ in range(tries):
        page.mouse.click(*_robot_on_page(page, rid))
        try:
            page.wait_for_function(f"() => fieldConsole.selected() === '{rid}'", timeout=1500)
            return
        except playwright_api.TimeoutError:
            continue
    raise AssertionError(f"{rid} not selected after {tries} clicks on it")


def _ids_on_page(page: Any) -> list[str]:
    return sorted(page.eval_on_selector_all("#robots li", "els => els.map(e => e.dataset.id)"))


def _match_thread(
    scenario: Any, out: Path, endpoint: str, **kw: Any
) -> tuple[threading.Thread, list[BaseException]]:
    """A lockstep match on the router at ``endpoint``, to be started (the page opens first)."""
    errors: list[BaseException] = []

    def match() -> None:
        try:
            run_match(scenario, seed=0, out_dir=out, progress=False, router=endpoint, **kw)
        except BaseException as exc:
            errors.append(exc)

    return threading.Thread(target=match, daemon=True), errors


def test_live_match_in_the_browser(browser: Any, tmp_path: Path) -> None:
    scenario = load_scenario(SCENARIO)
    ids = sorted(r.id for r in scenario.robots)
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    with zenoh.open(make_config(ZenohEndpoints(mode="router", listen=(endpoint,)))):
        viewer, url = _viewer(tmp_path, "view", "--connect", endpoint)
        goals: list[dict[str, Any]] = []
        conf = make_config(ZenohEndpoints(mode="peer", connect=(endpoint,)))
        runner, errors = _match_thread(
            scenario, tmp_path / "run", endpoint, record=tmp_path / "match.mcap"
        )
        try:
            with zenoh.open(conf) as session:
                sub = session.declare_subscriber(
                    "soccer/field0/robot/b1/goal",
                    lambda s: goals.append(schemas.decode("goal", s.payload.to_bytes())),
                )
                page = browser.new_page()
                page_errors: list[str] = []
                page.on("pageerror", lambda e: page_errors.append(str(e)))
                page.goto(url)
                runner.start()
                # every robot, by id, while the match runs
                page.wait_for_function(
                    f"() => document.querySelector('#robot-count').textContent === "
                    f"'{len(ids)} robots'",
                    timeout=90_000,
                )
                assert _ids_on_page(page) == ids
                assert page.inner_text("#link").startswith("live")
                t0 = page.evaluate("() => fieldConsole.state().clock.time_s")
                page.wait_for_function(
                    f"() => fieldConsole.state().clock.time_s > {t0} + 1", timeout=30_000
                )
                # the referee's score
                page.wait_for_function(
                    "() => document.querySelector('#score-teams') !== null", timeout=30_000
                )
                score = page.inner_text("#score")
                assert "blue" in score and "yellow" in score and "points" in score
                # select b1: its planner's grid and histogram come over nav/debug
                _click_robot(page, "b1")
                page.wait_for_function(
                    "() => { const d = fieldConsole.state().debug;"
                    " return d && d.robot === 'b1' && d.histogram && d.grid; }",
                    timeout=30_000,
                )
                assert page.inner_text("#sel-id") == "b1"
                _shot(page, tmp_path / "viewer-live.png")
                # click the field: a goal on b1's goal key, where the click was
                before = len(goals)
                target = (-1.0, -3.5)
                page.mouse.click(
                    *page.evaluate("(p) => fieldConsole.worldToPage(p[0], p[1])", list(target))
                )
                assert wait_until(lambda: len(goals) > before, 10.0)
                g = goals[-1]
                assert abs(g["x_m"] - target[0]) < 0.05 and abs(g["y_m"] - target[1]) < 0.05
                page.wait_for_function(
                    "() => document.querySelector('#goal-status').className === 'ok'",
                    timeout=10_000,
                )
                assert "took the goal" in page.inner_text("#goal-status")
                page.wait_for_function(
                    "(p) => { const b1 = fieldConsole.state().robots.find((r) => r.id === 'b1');"
                    " return Math.hypot(b1.goal[0] - p[0], b1.goal[1] - p[1]) < 0.05; }",
                    arg=list(target),
                )
                runner.join(240.0)
                assert not runner.is_alive() and not errors, errors
                # the sim's last clock (running: false) reaches the page through the viewer
                page.wait_for_function(
                    "() => document.querySelector('#mode').textContent.includes('ended')",
                    timeout=30_000,
                )
                _shot(page, tmp_path / "viewer-live-end.png")
                assert not page_errors, page_errors
                page.close()
                sub.undeclare()
        finally:
            viewer.stop()
    assert (tmp_path / "match.mcap").stat().st_size > 10_000
    _replay_checks(browser, tmp_path, ids)


def _replay_checks(browser: Any, tmp_path: Path, ids: list[str]) -> None:
    """The recording in the console (play/pause, slider), then replayed onto Zenoh."""
    rec = tmp_path / "match.mcap"
    viewer, url = _viewer(tmp_path, "view-file", "--open", str(rec))
    try:
        page = browser.new_page()
        page.goto(url)
        page.wait_for_function("() => !document.querySelector('#playback').hidden")
        page.wait_for_function(
            f"() => document.querySelector('#robot-count').textContent === '{len(ids)} robots'"
        )
        assert _ids_on_page(page) == ids
        assert page.inner_text("#link").startswith("recording")
        page.click("#play")  # pause
        page.wait_for_function("() => fieldConsole.state().playback.playing === false")
        # the slider to the middle: the clock follows
        page.eval_on_selector(
            "#slider",
            "el => { el.value = 500; el.dispatchEvent(new Event('change')); }",
        )
        page.wait_for_function(
            "() => { const p = fieldConsole.state().playback;"
            " return Math.abs(p.position_s - p.duration_s / 2) < 0.5; }"
        )
        pb = page.evaluate("() => fieldConsole.state().playback")
        clock = page.evaluate("() => fieldConsole.state().clock.time_s")
        assert abs(clock - pb["position_s"]) < 0.5  # the slider is the match clock
        assert pb["duration_s"] > 10
        page.wait_for_timeout(500)
        _shot(page, tmp_path / "viewer-recording.png")
        page.click("#play")
        page.wait_for_function("() => fieldConsole.state().playback.playing === true")
        page.close()
    finally:
        viewer.stop()

    endpoint = f"tcp/127.0.0.1:{free_port()}"
    with zenoh.open(make_config(ZenohEndpoints(mode="router", listen=(endpoint,)))):
        viewer, url = _viewer(tmp_path, "view-replay", "--connect", endpoint, "--field", "replay")
        replay = ServiceProcess(
            "replay",
            ["replay", str(rec), "--connect", endpoint, "--field", "replay", "--speed", "1"],
            tmp_path / "logs",
        )
        try:
            page = browser.new_page()
            page.goto(url)
            replay.start()
            page.wait_for_function(
                f"() => document.querySelector('#robot-count').textContent === '{len(ids)} robots'",
                timeout=60_000,
            )
            assert _ids_on_page(page) == ids
            assert page.inner_text("#scenario-name") == SCENARIO
            assert page.inner_text("#link") == "live · replay"
            page.close()
        finally:
            replay.stop()
            viewer.stop()


def test_secure_profile_the_page_shows_the_refused_goal(browser: Any, tmp_path: Path) -> None:
    """The viewer principal may read the field but put nothing: its goal is refused."""
    from services import secure

    scenario = load_scenario("soccer-2")
    profile = secure.ensure_credentials(tmp_path / "creds", ["b1", "y1"], "field0")
    endpoint = f"tls/127.0.0.1:{free_port()}"
    router = ServiceProcess(
        "router",
        ["router", "--listen", endpoint, "--config", str(profile.router_config)],
        tmp_path / "logs",
    ).start()
    port = int(endpoint.rsplit(":", 1)[1])
    assert wait_port("127.0.0.1", port, 30.0, router.alive), router.output()
    viewer_conf = ["--config", str(profile.viewer), "--zenoh-mode", "client", "--connect", endpoint]
    viewer, url = _viewer(tmp_path, "view", *viewer_conf)
    runner, errors = _match_thread(scenario, tmp_path / "run", endpoint, secure=profile.dir)
    goals: list[bytes] = []
    conf = make_config(
        ZenohEndpoints(mode="client", connect=(endpoint,), config_file=profile.viewer)
    )
    try:
        with zenoh.open(conf) as session:
            sub = session.declare_subscriber(
                "soccer/field0/robot/b1/goal", lambda s: goals.append(s.payload.to_bytes())
            )
            page = browser.new_page()
            page.goto(url)
            runner.start()
            page.wait_for_function(
                "() => document.querySelector('#robot-count').textContent === '2 robots'",
                timeout=90_000,
            )
            _click_robot(page, "b1")
            page.mouse.click(*page.evaluate("() => fieldConsole.worldToPage(0.0, 3.0)"))
            page.wait_for_function(
                "() => document.querySelector('#goal-status').className === 'refused'",
                timeout=20_000,
            )
            assert "refused" in page.inner_text("#goal-status")
            shown = page.evaluate(
                "() => fieldConsole.state().robots.find((r) => r.id === 'b1').goal"
            )
            assert shown != [0.0, 3.0]  # the page keeps the goal b1 has
            _shot(page, tmp_path / "viewer-refused.png")
            # the sim's own goal may pass; the viewer's (0, 3) never reached the goal key
            put = [schemas.decode("goal", g) for g in goals]
            assert not [g for g in put if abs(g["x_m"]) < 0.1 and abs(g["y_m"] - 3.0) < 0.1]
            runner.join(240.0)
            assert not runner.is_alive() and not errors, errors
            page.close()
            sub.undeclare()
    finally:
        viewer.stop()
        router.stop()
