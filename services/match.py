"""A full match over Zenoh as separate processes: router, referee, nav services, simulator.

This is ``pfoa-soccer run`` with the Zenoh transport (the default): each part is its own
``pfoa-soccer`` process, talking only through a router on loopback (an ephemeral port unless
``router`` names one).  The simulator writes ``results.json``; the referee's score is what the
scoreboard shows.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import os
import tempfile
import time
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from services.procs import ServiceProcess, free_port, wait_port
from sim.scenario import Scenario

__all__ = ["MatchConfig", "MatchError", "run_match"]

log = logging.getLogger(__name__)


class MatchError(RuntimeError):
    """A part of the match failed; the message names it and where its log is."""


@dataclass(frozen=True)
class MatchConfig:
    scenario_ref: str  # built-in name or TOML path (what each process loads)
    seed: int = 0
    planner: str | None = None
    out_dir: Path | None = None
    progress: bool = True
    router: str | None = None  # connect to this router instead of starting one
    field: str = "field0"
    match_id: str | None = None
    # None: one per core this process may run on, at most six (default_nav_processes)
    max_nav_processes: int | None = None
    referee: bool = True
    db_path: Path | None = None
    mode: str | None = None  # lockstep / realtime override
    startup_timeout_s: float = 60.0
    extra_sim_args: tuple[str, ...] = ()
    env: dict[str, str] = dataclasses.field(default_factory=dict)
    # secure profile (services.secure): the credentials directory; TLS router, per-principal
    # configs, one nav process per robot (each its own principal)
    secure: Path | None = None
    record: Path | None = None  # record the field to this MCAP file (services.recording)
    view: str | None = None  # serve the field console on this HOST:PORT during the match


def default_nav_processes() -> int:
    """How many nav processes a match starts by default: one per core this process may run
    on, at most six.  A process plans its robots one after the other under one interpreter
    lock, so more processes than cores add no planning in parallel, only each process's fixed
    cost (every robot's pose arrives in each); the results are the same with any count."""
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # not on Linux
        cores = os.cpu_count() or 1
    return max(1, min(6, cores))


def _chunks(items: list[str], n: int) -> list[list[str]]:
    n = max(1, min(n, len(items)))
    size = math.ceil(len(items) / n)
    return [items[i : i + size] for i in range(0, len(items), size)]


def run_match(
    scenario: Scenario,
    *,
    seed: int = 0,
    planner: str | None = None,
    out_dir: Path | None = None,
    progress: bool = True,
    scenario_ref: str | None = None,
    **kwargs: Any,
) -> Any:
    """Run ``scenario`` over Zenoh; return the sim's RunResult (as written to results.json)."""
    cfg = MatchConfig(
        scenario_ref=scenario_ref or scenario.name,
        seed=seed,
        planner=planner,
        out_dir=out_dir,
        progress=progress,
        **kwargs,
    )
    return run_match_config(scenario, cfg)


def run_match_config(scenario: Scenario, cfg: MatchConfig) -> Any:
    """Start router, observers, referee, navs and sim (in that order), wait for the sim, then
    collect the referee's score and the sim's results; every child is stopped, newest first."""
    match = _Match(scenario, cfg)
    try:
        return match.run()
    finally:
        match.stop_all()


class _Match:
    """One match's processes and the paths they share (``run_match_config`` drives it)."""

    def __init__(self, scenario: Scenario, cfg: MatchConfig) -> None:
        self.scenario = scenario
        self.cfg = cfg
        self.match_id = cfg.match_id or f"{scenario.name}-s{cfg.seed}-{uuid.uuid4().hex[:8]}"
        self.out_dir = cfg.out_dir or Path(tempfile.mkdtemp(prefix="pfoa-match-"))
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.log_dir = self.out_dir / "logs"
        self.procs: list[ServiceProcess] = []
        self.profile = _secure_profile(scenario, cfg)

    def as_(self, principal: str) -> list[str]:
        """The secure profile's config for one principal (nothing without the profile)."""
        if self.profile is None:
            return []
        return ["--config", str(self.profile.config(principal)), "--zenoh-mode", "client"]

    def run(self) -> Any:
        from sim.runner import load_results

        endpoint = self.start_router()
        common = ["--connect", endpoint, "--field", self.cfg.field]
        self.procs += _observers(self.cfg, common, self.match_id, self.log_dir, self.as_)
        self.start_referee(common)
        self.start_navs(common)
        self.wait_sim(self.start_sim(common))
        self.write_score(endpoint)
        return load_results(self.out_dir)

    def stop_all(self) -> None:
        for p in reversed(self.procs):
            p.stop()

    def _start(self, name: str, args: list[str], **kw: Any) -> ServiceProcess:
        proc = ServiceProcess(name, args, self.log_dir, self.cfg.env).start(**kw)
        self.procs.append(proc)
        return proc

    def start_router(self) -> str:
        """The router's endpoint: ``cfg.router`` as given, or a router started on a free port."""
        if self.cfg.router:
            return self.cfg.router
        port = free_port()
        endpoint = f"{'tls' if self.profile else 'tcp'}/127.0.0.1:{port}"
        router_args = ["router", "--listen", endpoint, "--field", self.cfg.field]
        if self.profile is not None:
            router_args += ["--config", str(self.profile.router_config)]
        router = self._start("router", router_args)
        if not wait_port("127.0.0.1", port, self.cfg.startup_timeout_s, router.alive):
            raise MatchError(f"router did not open {endpoint}; see {router.log_path}")
        return endpoint

    def start_referee(self, common: list[str]) -> None:
        if not (self.cfg.referee and _referee_available()):
            return
        db = self.cfg.db_path or self.out_dir / "referee.sqlite"
        args = ["referee", "serve", *common, "--match-id", self.match_id, "--db", str(db)]
        self._start("referee", [*args, "--scenario", self.cfg.scenario_ref, *self.as_("referee")])

    def start_navs(self, common: list[str]) -> None:
        """One nav process per robot in the secure profile, else at most max_nav_processes."""
        navigated = [r.id for r in self.scenario.navigated]
        most = self.cfg.max_nav_processes or default_nav_processes()
        n_nav = len(navigated) if self.profile is not None else most
        for i, group in enumerate(_chunks(navigated, n_nav)):
            args = ["nav", *common, "--robots", ",".join(group)]
            if self.profile is not None:
                args += self.as_(f"nav-{group[0]}")
            if self.cfg.planner:
                args += ["--planner", self.cfg.planner]
            self._start(f"nav-{i}", args)

    def start_sim(self, common: list[str]) -> ServiceProcess:
        cfg, match_id = self.cfg, self.match_id
        sim_args = [
            "sim",
            *common,
            "--scenario",
            cfg.scenario_ref,
            "--seed",
            str(cfg.seed),
            "--match-id",
            match_id,
            "--out",
            str(self.out_dir),
            *(["--planner", cfg.planner] if cfg.planner else []),
            *(["--mode", cfg.mode] if cfg.mode else []),
            *(
                ["--wait-for", f"referee/{match_id}"]
                if cfg.referee and _referee_available()
                else []
            ),
            *(["--wait-for", f"recorder/{match_id}"] if cfg.record is not None else []),
            *([] if cfg.progress else ["--no-progress"]),
            *self.as_("sim"),
            *cfg.extra_sim_args,
        ]
        return self._start("sim", sim_args, stderr_to_console=cfg.progress)

    def wait_sim(self, sim: ServiceProcess) -> None:
        """Until the sim exits 0; a child that dies first, a timeout or a failing sim raise."""
        t0 = time.monotonic()
        limit_s = self.cfg.startup_timeout_s + self.scenario.duration_s * 20 + 60
        while True:
            rc = sim.wait(0.5)
            if rc is not None:
                break
            dead = [p for p in self.procs if p is not sim and not p.alive()]
            if dead:
                raise MatchError(
                    f"{dead[0].name} exited early (code {_code(dead[0])}); "
                    f"see {dead[0].log_path}:\n{dead[0].output()[-2000:]}"
                )
            if time.monotonic() - t0 > limit_s:
                raise MatchError(f"match exceeded {limit_s:.0f} s; see logs in {self.log_dir}")
        if rc != 0:
            raise MatchError(
                f"sim exited with code {rc}; see {sim.log_path}:\n{sim.output()[-2000:]}"
            )

    def write_score(self, endpoint: str) -> None:
        """The referee's final score to score.json (when there is a referee and it answered)."""
        if not (self.cfg.referee and _referee_available()):
            return
        viewer = self.profile.viewer if self.profile else None
        score = _referee_score(endpoint, self.cfg.field, self.match_id, self.out_dir, viewer=viewer)
        if score is not None:
            (self.out_dir / "score.json").write_text(json.dumps(score, indent=2))


def _observers(
    cfg: MatchConfig, common: list[str], match_id: str, log_dir: Path, as_: Any
) -> list[ServiceProcess]:
    """The field console (``view``) and the recorder, when asked for, started and ready."""
    out: list[ServiceProcess] = []
    if cfg.view is not None:
        viewer = ServiceProcess(
            "viewer", ["view", *common, "--http", cfg.view, *as_("viewer")], log_dir, cfg.env
        )
        out.append(viewer.start())
        host, _, port = cfg.view.rpartition(":")
        if not wait_port(host or "127.0.0.1", int(port), cfg.startup_timeout_s, viewer.alive):
            for p in out:
                p.stop()
            raise MatchError(f"the field console did not open {cfg.view}; see {viewer.log_path}")
        print(f"field console: http://{cfg.view}/", flush=True)
    if cfg.record is not None:
        rec_args = ["record", *common, "--out", str(cfg.record), "--id", match_id]
        rec_args += as_("recorder")
        out.append(ServiceProcess("recorder", rec_args, log_dir, cfg.env).start())
    return out


def _referee_available() -> bool:
    try:
        import services.referee.service  # noqa: F401
    except ModuleNotFoundError:
        return False
    return True


def _secure_profile(scenario: Scenario, cfg: MatchConfig) -> Any:
    if cfg.secure is None:
        return None
    from services.secure import ensure_credentials

    try:
        return ensure_credentials(cfg.secure, [r.id for r in scenario.navigated], cfg.field)
    except (ValueError, OSError) as exc:
        raise MatchError(f"secure profile in {cfg.secure}: {exc}") from exc


def _referee_score(
    endpoint: str,
    field_name: str,
    match_id: str,
    out_dir: Path,
    timeout_s: float = 10.0,
    viewer: Path | None = None,
) -> dict[str, Any] | None:
    """The referee's score once it has processed the sim's last truth tick and contact."""
    import zenoh

    import schemas
    from schemas import keys
    from services.transport import ZenohEndpoints, make_config

    stats = json.loads((out_dir / "sim_stats.json").read_text())
    want_tick = int(stats.get("last_truth_tick", -1))
    want_seq = int(stats.get("last_contact_seq", -1))
    conf = make_config(ZenohEndpoints(mode="client", connect=(endpoint,), config_file=viewer))
    selector = f"{keys.field_key(field_name, 'referee_score')}?match_id={match_id}"
    score: dict[str, Any] | None = None
    deadline = time.monotonic() + timeout_s
    with zenoh.open(conf) as session:
        while time.monotonic() < deadline:
            for reply in session.get(selector, timeout=2.0):
                if reply.ok is None:
                    continue
                try:
                    score = schemas.decode("referee_score", reply.ok.payload.to_bytes())
                except schemas.SchemaError as exc:
                    log.warning("referee score reply rejected: %s", exc)
            if (
                score is not None
                and int(score.get("truth_tick", -1)) >= want_tick
                and int(score.get("contact_seq", -1)) >= want_seq
            ):
                return score
            time.sleep(0.1)
    if score is not None:
        log.warning(
            "referee score is behind the sim (tick %s of %s)", score.get("truth_tick"), want_tick
        )
    return score


def _code(p: ServiceProcess) -> str:
    return str(p.proc.returncode) if p.proc is not None else "?"
