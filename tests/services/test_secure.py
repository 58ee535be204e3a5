"""The secure profile over real Zenoh on loopback: TLS only, mTLS + password, default-deny ACL.

Zenoh's ACL denies silently (a denied put returns normally and is not delivered), so every
"cannot" here is checked on the receiving side — with a positive control in the same test that
the allowed path does deliver.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import stat
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import msgpack
import pytest
import zenoh

import schemas
from schemas import keys
from services import secure
from services.match import run_match
from services.procs import ServiceProcess, free_port, wait_port
from services.recording import read_recording
from services.transport import ZenohEndpoints, make_config
from sim.runner import run_inproc, write_results
from sim.scenarios import load_scenario

pytestmark = pytest.mark.timeout(120)

F = "field0"
ROBOTS = ("b1", "b2", "y1")


@pytest.fixture(scope="module")
def profile(tmp_path_factory: pytest.TempPathFactory) -> secure.SecureProfile:
    d = tmp_path_factory.mktemp("secure") / "creds"
    secure.make_credentials(d, secure.Roster(ROBOTS, F))
    return secure.load_profile(d)


@pytest.fixture(scope="module")
def router(profile: secure.SecureProfile) -> Iterator[str]:
    """The secure router (in this process), TLS on 127.0.0.1:<ephemeral>."""
    endpoint = f"tls/127.0.0.1:{free_port()}"
    conf = make_config(
        ZenohEndpoints(mode="router", listen=(endpoint,), config_file=profile.router_config)
    )
    with zenoh.open(conf):
        yield endpoint


def _conf(profile: secure.SecureProfile, principal: str, endpoint: str) -> zenoh.Config:
    """The rendered config of ``principal``, connecting to ``endpoint``, failing fast."""
    return make_config(
        ZenohEndpoints(
            mode="client",
            connect=(endpoint,),
            config_file=profile.config(principal),
            extra_json5={"connect/timeout_ms": "0"},
        )
    )


def _custom(
    endpoint: str,
    *,
    ca: Path | None,
    cert: tuple[Path, Path] | None,
    user: tuple[str, str] | None,
) -> zenoh.Config:
    """A client config built by hand: any of CA, client certificate and user/password."""
    values: dict[str, Any] = {
        "mode": "client",
        "connect/endpoints": [endpoint],
        "connect/timeout_ms": 0,
        "scouting/multicast/enabled": False,
    }
    if ca is not None:
        values["transport/link/tls/root_ca_certificate"] = str(ca)
    if cert is not None:
        values["transport/link/tls/enable_mtls"] = True
        values["transport/link/tls/connect_certificate"] = str(cert[0])
        values["transport/link/tls/connect_private_key"] = str(cert[1])
    if user is not None:
        values["transport/auth/usrpwd/user"] = user[0]
        values["transport/auth/usrpwd/password"] = user[1]
    conf = zenoh.Config()
    for k, v in values.items():
        conf.insert_json5(k, json.dumps(v))
    return conf


def _password(profile: secure.SecureProfile, principal: str) -> str:
    for line in (profile.dir / secure.DICTIONARY_FILE).read_text().splitlines():
        user, _, pw = line.partition(":")
        if user == principal:
            return pw
    raise KeyError(principal)


def _wait(pred: Callable[[], bool], timeout_s: float = 3.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(0.02)
    return pred()


def _send_until(send_round: Callable[[], None], seen: Callable[[], bool]) -> bool:
    """Send rounds of puts, 20 ms apart, until ``seen`` holds (at least 5 rounds, at most 20 s).
    A subscription declared a moment ago reaches the router asynchronously, and a put that gets
    there first is lost: the allowed flows are sent again until they arrive, however slowly the
    declarations propagate, and every round tries the denied ones again too."""
    deadline = time.monotonic() + 20.0
    rounds = 0
    while rounds < 5 or (not seen() and time.monotonic() < deadline):
        send_round()
        rounds += 1
        time.sleep(0.02)
    return _wait(seen)


class _Inbox:
    """Keys (and payloads) a subscriber received, thread-safe."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.samples: list[tuple[str, bytes]] = []

    def __call__(self, sample: zenoh.Sample) -> None:
        with self.lock:
            self.samples.append((str(sample.key_expr), sample.payload.to_bytes()))

    def key_set(self) -> set[str]:
        with self.lock:
            return {k for k, _ in self.samples}


# ------------------------------------------------------------------------------ credentials
def test_credentials_are_private_unique_and_incremental(
    profile: secure.SecureProfile, tmp_path: Path
) -> None:
    d = profile.dir
    names = {p.name for p in secure.principals(profile.roster)}
    assert {"sim", "referee", "viewer", "nav-b1", "nav-b2", "robot-y1", "localize-b2"} <= names
    for name in [*names, "router", "ca"]:
        assert stat.S_IMODE((d / f"{name}.key").stat().st_mode) == 0o600, name
    for name in names:
        assert stat.S_IMODE((d / f"{name}.json5").stat().st_mode) == 0o600, name
        zenoh.Config.from_file(str(d / f"{name}.json5"))  # a valid Zenoh config
    assert stat.S_IMODE((d / secure.DICTIONARY_FILE).stat().st_mode) == 0o600
    passwords = profile.secrets()
    assert len(passwords) == len(names) == len(set(passwords))
    assert all(len(pw) >= 24 for pw in passwords)
    router_text = profile.router_config.read_text()
    assert not any(pw in router_text for pw in passwords)  # the router has the dictionary only
    assert '"default_permission": "deny"' in router_text
    assert "tcp/" not in router_text and "tcp/" not in (d / "nav-b1.json5").read_text()
    # nav-b1 may put on its own keys only
    rules = {r["id"]: r for r in secure.acl(profile.roster)["rules"]}
    assert rules["nav-b1/publish"]["key_exprs"] == [
        "soccer/field0/robot/b1/cmd/**",
        "soccer/field0/robot/b1/nav/**",
    ]
    # adding a robot keeps the CA and every existing key and password, drops a removed one
    copy = tmp_path / "copy"
    secure.make_credentials(copy, secure.Roster(("b1", "b2"), F))
    before = {
        "ca": (copy / "ca.crt").read_bytes(),
        "key": (copy / "nav-b1.key").read_bytes(),
        "pw": secure.load_profile(copy).secrets(),
    }
    prof2 = secure.ensure_credentials(copy, ["b1", "y7"], F)
    assert prof2.roster.robots == ("b1", "b2", "y7")
    assert (copy / "ca.crt").read_bytes() == before["ca"]
    assert (copy / "nav-b1.key").read_bytes() == before["key"]
    assert set(before["pw"]) < set(prof2.secrets())
    assert (copy / "nav-y7.json5").is_file()
    secure.make_credentials(copy, secure.Roster(("b1", "y7"), F))
    assert not (copy / "nav-b2.json5").exists() and not (copy / "nav-b2.key").exists()
    assert "nav-b2" not in (copy / secure.DICTIONARY_FILE).read_text()
    assert "nav-b2" not in (copy / "router.json5").read_text()


def test_the_recorder_listens_and_asks_like_a_viewer_and_holds_only_its_token(
    profile: secure.SecureProfile, tmp_path: Path
) -> None:
    rules = {r["id"]: r for r in secure.acl(profile.roster)["rules"]}
    mine = {rid.split("/", 1)[1]: r for rid, r in rules.items() if rid.startswith("recorder/")}
    puts = [r for r in mine.values() if "ingress" in r["flows"] and "put" in r["messages"]]
    assert puts == []
    assert mine["declare-subscriber"]["key_exprs"] == [f"soccer/{F}/**"]
    assert mine["liveliness-token"]["key_exprs"] == [f"soccer/{F}/alive/recorder/*"]
    # a profile made before the recorder existed is completed, keeping every other credential
    copy = tmp_path / "old"
    secure.make_credentials(copy, secure.Roster(("b1",), F))
    for suffix in (".json5", ".key", ".crt"):
        (copy / f"recorder{suffix}").unlink()
    ca = (copy / "ca.crt").read_bytes()
    prof = secure.ensure_credentials(copy, ["b1"], F)
    assert prof.config("recorder").is_file() and (copy / "ca.crt").read_bytes() == ca


def test_make_credentials_script(tmp_path: Path) -> None:
    import subprocess

    root = Path(__file__).resolve().parents[2]
    # the default output directory is git-ignored, and no key is tracked
    assert root / "deploy/secure/generated" == secure.DEFAULT_DIR
    ignored = subprocess.run(
        ["git", "check-ignore", "-q", "deploy/secure/generated/ca.key"], cwd=root, timeout=10
    )
    assert ignored.returncode == 0
    tracked = subprocess.run(
        ["git", "grep", "-l", "-E", "BEGIN (EC |RSA )?PRIVATE KEY"], cwd=root,
        capture_output=True, text=True,
        timeout=30,
    )  # fmt: skip
    assert tracked.stdout == ""
    out = tmp_path / "gen"
    res = subprocess.run(
        ["bash", str(root / "deploy/secure/make-credentials.sh"), "--robots", "b1,y1",
         "--out", str(out), "--host", "127.0.0.1", "--host", "field-router.local"],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    prof = secure.load_profile(out)
    assert prof.roster.robots == ("b1", "y1")
    assert prof.roster.hosts == ("127.0.0.1", "field-router.local")
    assert not any(pw in res.stdout + res.stderr for pw in prof.secrets())
    bad = subprocess.run(
        ["bash", str(root / "deploy/secure/make-credentials.sh"), "--robots", "B 1",
         "--out", str(tmp_path / "bad")],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert bad.returncode == 2 and "must match" in bad.stderr


# ------------------------------------------------------------------------ who may connect
def test_only_a_principal_with_certificate_and_password_connects(
    profile: secure.SecureProfile, router: str, tmp_path: Path
) -> None:
    d = profile.dir
    ca, cert = d / "ca.crt", (d / "nav-b1.crt", d / "nav-b1.key")
    good = ("nav-b1", _password(profile, "nav-b1"))
    # another field's CA: a certificate with the right name, but not signed by our CA
    other = tmp_path / "other"
    secure.make_credentials(other, secure.Roster(("b1",), F))
    foreign_cert = (other / "nav-b1.crt", other / "nav-b1.key")

    # the positive controls: the rendered config and the same parts by hand
    with zenoh.open(_conf(profile, "nav-b1", router)) as s:
        assert s.info.routers_zid()
    with zenoh.open(_custom(router, ca=ca, cert=cert, user=good)) as s:
        assert s.info.routers_zid()

    refused = {
        "no credentials": _custom(router, ca=ca, cert=None, user=None),
        "password, no certificate": _custom(router, ca=ca, cert=None, user=good),
        "certificate, no password": _custom(router, ca=ca, cert=cert, user=None),
        "wrong password": _custom(router, ca=ca, cert=cert, user=("nav-b1", "not-it")),
        "unknown user": _custom(router, ca=ca, cert=cert, user=("nav-b9", good[1])),
        "without the CA": _custom(router, ca=None, cert=cert, user=good),
        "another CA": _custom(router, ca=other / "ca.crt", cert=cert, user=good),
        "certificate of another CA": _custom(router, ca=ca, cert=foreign_cert, user=good),
        "plain TCP": _custom(router.replace("tls/", "tcp/"), ca=ca, cert=cert, user=good),
    }
    for what, conf in refused.items():
        t0 = time.monotonic()
        with pytest.raises(zenoh.ZError):
            zenoh.open(conf).close()
        assert time.monotonic() - t0 < 10, what

    # a *peer* without credentials opens (peers do not fail on a refused link) but is alone
    peer = _custom(router, ca=ca, cert=None, user=None)
    for k, v in {
        "mode": '"peer"',
        "connect/exit_on_failure": "false",
        "listen/endpoints": '["tcp/127.0.0.1:0"]',
    }.items():
        peer.insert_json5(k, v)
    clock = keys.field_key(F, "clock")
    with zenoh.open(_conf(profile, "sim", router)) as sim, zenoh.open(peer) as lone:
        inbox = _Inbox()
        sub = lone.declare_subscriber(clock, inbox)
        time.sleep(0.3)
        for _ in range(5):
            sim.put(clock, b"tick")
        time.sleep(0.3)
        assert lone.info.routers_zid() == [] and lone.info.peers_zid() == []
        assert inbox.samples == []
        sub.undeclare()


def test_the_acl_needs_both_certificate_name_and_user_name(
    profile: secure.SecureProfile, router: str
) -> None:
    """nav-b1's certificate with the sim's password connects, but is no principal: nothing."""
    d = profile.dir
    mixed = _custom(
        router,
        ca=d / "ca.crt",
        cert=(d / "nav-b1.crt", d / "nav-b1.key"),
        user=("sim", _password(profile, "sim")),
    )
    wheels_b1 = keys.robot_key(F, "b1", "wheels")
    ir_b1 = keys.robot_key(F, "b1", "ir")
    with (
        zenoh.open(_conf(profile, "sim", router)) as sim,
        zenoh.open(_conf(profile, "nav-b1", router)) as nav,
        zenoh.open(mixed) as impostor,
    ):
        at_sim, at_nav, at_impostor = _Inbox(), _Inbox(), _Inbox()
        subs = [
            sim.declare_subscriber(keys.robot_pattern(F, "wheels"), at_sim),
            nav.declare_subscriber(ir_b1, at_nav),
            impostor.declare_subscriber(ir_b1, at_impostor),
            impostor.declare_subscriber(keys.robot_pattern(F, "wheels"), at_impostor),
        ]

        def send_round() -> None:
            impostor.put(wheels_b1, b"impostor")  # not delivered
            nav.put(wheels_b1, b"nav")
            sim.put(ir_b1, b"ir")

        assert _send_until(
            send_round, lambda: wheels_b1 in at_sim.key_set() and ir_b1 in at_nav.key_set()
        )
        time.sleep(0.3)
        assert {p for _, p in at_sim.samples} == {b"nav"}
        # (a session delivers its own puts to its own subscribers without the router)
        assert [p for _, p in at_impostor.samples if p != b"impostor"] == []
        for s in subs:
            s.undeclare()


# ----------------------------------------------------------------------- what each may do
def test_nav_b1_cannot_drive_or_read_b2(profile: secure.SecureProfile, router: str) -> None:
    wheels = {r: keys.robot_key(F, r, "wheels") for r in ("b1", "b2")}
    status_b2 = keys.robot_key(F, "b2", "nav_status")
    ir = {r: keys.robot_key(F, r, "ir") for r in ("b1", "b2")}
    with (
        zenoh.open(_conf(profile, "sim", router)) as sim,
        zenoh.open(_conf(profile, "robot-b2", router)) as robot_b2,
        zenoh.open(_conf(profile, "viewer", router)) as viewer,
        zenoh.open(_conf(profile, "nav-b1", router)) as nav_b1,
    ):
        at_sim, at_robot, at_viewer, at_nav = _Inbox(), _Inbox(), _Inbox(), _Inbox()
        subs = [
            sim.declare_subscriber(keys.robot_pattern(F, "wheels"), at_sim),
            robot_b2.declare_subscriber(wheels["b2"], at_robot),
            viewer.declare_subscriber(f"soccer/{F}/**", at_viewer),
            nav_b1.declare_subscriber(ir["b1"], at_nav),
            nav_b1.declare_subscriber(ir["b2"], at_nav),  # not its robot: denied
        ]
        pub_b1 = nav_b1.declare_publisher(wheels["b1"])
        pub_b2 = nav_b1.declare_publisher(wheels["b2"])
        cmd = schemas.encode(
            "wheels", {"tick": 1, "time_s": 0.05, "wheel_speeds_radps": [9.0, 9.0, 9.0]}
        )

        def send_round() -> None:
            pub_b1.put(cmd)
            pub_b2.put(cmd)  # returns normally, is not delivered
            nav_b1.put(wheels["b2"], cmd)
            nav_b1.put(status_b2, b"x")
            nav_b1.put(keys.field_key(F, "clock"), b"forged")
            sim.put(ir["b1"], b"ir")
            sim.put(ir["b2"], b"ir")

        assert _send_until(
            send_round,
            lambda: (
                wheels["b1"] in at_sim.key_set()
                and wheels["b1"] in at_viewer.key_set()
                and ir["b1"] in at_nav.key_set()
            ),
        )
        time.sleep(0.3)
        assert at_sim.key_set() == {wheels["b1"]}
        assert at_robot.samples == []  # robot b2 got no command at all
        assert wheels["b2"] not in at_viewer.key_set() and status_b2 not in at_viewer.key_set()
        assert keys.field_key(F, "clock") not in at_viewer.key_set()
        assert at_nav.key_set() == {ir["b1"]}

        # nav-b1 answers its own state only
        q_b1 = nav_b1.declare_queryable(
            keys.robot_key(F, "b1", "robot_state"), lambda q: q.reply(q.key_expr, b"b1")
        )
        q_b2 = nav_b1.declare_queryable(
            keys.robot_key(F, "b2", "robot_state"), lambda q: q.reply(q.key_expr, b"b2")
        )

        def ask(key: str) -> list[bytes]:
            return [r.ok.payload.to_bytes() for r in viewer.get(key, timeout=1.0) if r.ok]

        # (the queryables' declarations reach the router asynchronously: asked until b1 answers)
        assert _wait(lambda: ask(keys.robot_key(F, "b1", "robot_state")) == [b"b1"], 20.0)
        assert ask(keys.robot_key(F, "b2", "robot_state")) == []
        q_b1.undeclare()
        q_b2.undeclare()
        for s in subs:
            s.undeclare()


def test_viewer_reads_and_queries_but_cannot_put(
    profile: secure.SecureProfile, router: str
) -> None:
    with (
        zenoh.open(_conf(profile, "sim", router)) as sim,
        zenoh.open(_conf(profile, "referee", router)) as referee,
        zenoh.open(_conf(profile, "nav-y1", router)) as nav_y1,
        zenoh.open(_conf(profile, "viewer", router)) as viewer,
    ):
        at_sim, at_nav, at_viewer, at_referee = _Inbox(), _Inbox(), _Inbox(), _Inbox()
        subs = [
            sim.declare_subscriber(keys.robot_pattern(F, "wheels"), at_sim),
            nav_y1.declare_subscriber(keys.robot_key(F, "y1", "goal"), at_nav),
            referee.declare_subscriber(keys.field_key(F, "truth"), at_referee),
            viewer.declare_subscriber(keys.field_key(F, "clock"), at_viewer),
        ]
        scenario = sim.declare_queryable(
            keys.field_key(F, "scenario"), lambda q: q.reply(q.key_expr, b"scenario")
        )
        fake_score = viewer.declare_queryable(  # denied: nobody reaches it
            keys.field_key(F, "referee_score"), lambda q: q.reply(q.key_expr, b"fake")
        )
        token = viewer.liveliness().declare_token(keys.alive_key(F, "nav", "y1"))  # denied

        def send_round() -> None:
            viewer.put(keys.robot_key(F, "y1", "wheels"), b"w")
            viewer.put(keys.robot_key(F, "y1", "goal"), b"g")
            viewer.put(keys.field_key(F, "truth"), b"t")
            viewer.put(keys.field_key(F, "referee_event"), b"e")
            sim.put(keys.field_key(F, "clock"), b"clock")
            sim.put(keys.robot_key(F, "y1", "goal"), b"sim-goal")

        assert _send_until(send_round, lambda: bool(at_viewer.samples) and bool(at_nav.samples))
        time.sleep(0.3)
        assert at_sim.samples == [] and at_referee.samples == []
        assert {p for _, p in at_nav.samples} == {b"sim-goal"}
        replies = [r.ok.payload.to_bytes() for r in viewer.get(keys.field_key(F, "scenario"),
                                                                timeout=1.0) if r.ok]  # fmt: skip
        assert replies == [b"scenario"]
        assert not [r for r in referee.get(keys.field_key(F, "referee_score"), timeout=0.5)]
        alive = [r for r in sim.liveliness().get(f"soccer/{F}/alive/**", timeout=0.5) if r.ok]
        assert alive == []
        token.undeclare()
        fake_score.undeclare()
        scenario.undeclare()
        for s in subs:
            s.undeclare()


# ------------------------------------------------------------------------- a whole match
def _results(out: Path) -> dict[str, Any]:
    return json.loads((out / "results.json").read_text())


class _Attacker:
    """Floods y1's wheel key with full-speed spins, tagged with the current tick."""

    def __init__(self, conf: zenoh.Config) -> None:
        self.conf = conf
        self.stop = threading.Event()
        self.tick = 0
        self.puts = 0
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _on_clock(self, sample: zenoh.Sample) -> None:
        with contextlib.suppress(schemas.SchemaError):
            self.tick = int(schemas.decode("clock", sample.payload.to_bytes())["tick"])

    def _run(self) -> None:
        key = keys.robot_key(F, "y1", "wheels")
        with zenoh.open(self.conf) as s:
            sub = s.declare_subscriber(keys.field_key(F, "clock"), self._on_clock)
            while not self.stop.is_set():
                t = self.tick
                msg = {"tick": t, "time_s": t * 0.05, "wheel_speeds_radps": [-30.0, 30.0, -30.0]}
                s.put(key, schemas.encode("wheels", msg))
                self.puts += 1
                time.sleep(0.001)
            sub.undeclare()

    def __enter__(self) -> _Attacker:
        self.thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop.set()
        self.thread.join(10)


def _router_process(name: str, endpoint: str, log_dir: Path, config: Path | None) -> ServiceProcess:
    args = ["router", "--listen", endpoint, "--field", F]
    if config is not None:
        args += ["--config", str(config)]
    proc = ServiceProcess(name, args, log_dir).start()
    port = int(endpoint.rsplit(":", 1)[1])
    assert wait_port("127.0.0.1", port, 20, proc.alive), proc.output()
    return proc


def test_secure_match_gives_the_plain_results_and_a_rogue_nav_changes_nothing(
    profile: secure.SecureProfile, tmp_path: Path
) -> None:
    scenario = dataclasses.replace(load_scenario("soccer-2"), duration_s=20.0)
    kw: dict[str, Any] = dict(
        seed=7,
        progress=False,
        scenario_ref="soccer-2",
        extra_sim_args=("--duration", "20", "--command-timeout", "15", "--wait-nav", "30"),
    )
    clean_dir = tmp_path / "inproc"
    write_results(run_inproc(scenario, seed=7, progress=False), clean_dir)
    clean = _results(clean_dir)
    assert clean["robots"]

    # the control: without the profile, a rogue peer flooding y1's wheels changes y1's run
    plain_ep = f"tcp/127.0.0.1:{free_port()}"
    plain_router = _router_process("router-plain", plain_ep, tmp_path / "logs", None)
    try:
        attacker_conf = make_config(ZenohEndpoints(mode="client", connect=(plain_ep,)))
        with _Attacker(attacker_conf) as attack:
            run_match(scenario, out_dir=tmp_path / "plain", router=plain_ep, **kw)
        assert attack.puts > 100
    finally:
        plain_router.stop()
    plain = _results(tmp_path / "plain")
    assert plain != clean

    # the secure profile: nav-b1's credentials flooding y1's wheels are denied
    ep = f"tls/127.0.0.1:{free_port()}"
    router = _router_process("router-secure", ep, tmp_path / "secure" / "logs",
                             profile.router_config)  # fmt: skip
    try:
        with _Attacker(_conf(profile, "nav-b1", ep)) as attack:
            run_match(
                scenario,
                out_dir=tmp_path / "secure",
                router=ep,
                secure=profile.dir,
                record=tmp_path / "secure" / "match.mcap",
                **kw,
            )
        assert attack.puts > 100
    finally:
        router.stop()
    out = tmp_path / "secure"
    assert _results(out) == clean
    # the recorder ran as its own principal and got the match: every truth tick, in order
    truth = [m for m in read_recording(out / "match.mcap") if m.key == f"soccer/{F}/truth"]
    ticks = [msgpack.unpackb(m.payload)["tick"] for m in truth]
    assert len(ticks) > 100 and ticks == sorted(ticks) and len(set(ticks)) == len(ticks)
    score = json.loads((out / "score.json").read_text())
    for r in clean["robots"]:
        if r["navigated"] and r["reached"]:
            assert score["robots"][r["id"]]["arrived"], score["robots"][r["id"]]
    # the services ran as their principals: each nav process with its own robot's config
    logs = sorted((out / "logs").glob("*.log"))
    assert {p.stem for p in logs} >= {"router-secure", "referee", "sim", "nav-0", "nav-1"}
    # no password in any log, results or score file
    text = "".join(p.read_text(errors="replace") for p in logs)
    text += (out / "results.json").read_text() + (out / "score.json").read_text()
    text += (out / "sim_stats.json").read_text()
    assert text
    for pw in profile.secrets():
        assert pw not in text


def test_run_command_takes_secure_with_an_optional_directory(tmp_path: Path) -> None:
    from services.cli import build_parser, main

    parser = build_parser()
    assert parser.parse_args(["run"]).secure is None
    assert parser.parse_args(["run", "--secure"]).secure == secure.DEFAULT_DIR
    assert parser.parse_args(["run", "--secure", str(tmp_path)]).secure == tmp_path
    assert main(["run", "--transport", "inproc", "--secure", str(tmp_path)]) == 2
    assert not list(tmp_path.iterdir())  # nothing created for a refused run


def test_a_real_robot_and_its_localize_stick_to_their_own_keys(
    profile: secure.SecureProfile, router: str
) -> None:
    k = {(r, kind): keys.robot_key(F, r, kind) for r in ("b1", "b2") for kind in keys.ROBOT_KINDS}
    with (
        zenoh.open(_conf(profile, "robot-b1", router)) as robot,
        zenoh.open(_conf(profile, "localize-b1", router)) as loc,
        zenoh.open(_conf(profile, "nav-b1", router)) as nav,
        zenoh.open(_conf(profile, "viewer", router)) as viewer,
    ):
        at_loc, at_nav, at_robot, at_viewer = _Inbox(), _Inbox(), _Inbox(), _Inbox()
        at_wide = _Inbox()
        subs = [
            loc.declare_subscriber(f"soccer/{F}/robot/*/gps", at_wide),  # wider than allowed
            loc.declare_subscriber(k[("b1", "imu")], at_loc),
            loc.declare_subscriber(k[("b1", "wheels")], at_loc),  # its filter's control input
            nav.declare_subscriber(k[("b1", "pose")], at_nav),
            nav.declare_subscriber(k[("b1", "ir")], at_nav),
            robot.declare_subscriber(k[("b1", "wheels")], at_robot),
            viewer.declare_subscriber(f"soccer/{F}/**", at_viewer),
        ]

        def send_round() -> None:
            for kind in ("ir", "gps", "imu"):
                robot.put(k[("b1", kind)], b"own")
                robot.put(k[("b2", kind)], b"other")  # another robot's sensors: denied
            robot.put(k[("b1", "goal")], b"goal")  # goals are not a robot's to set
            robot.put(k[("b2", "wheels")], b"w")
            loc.put(k[("b1", "pose")], b"pose")
            loc.put(k[("b2", "pose")], b"other")
            nav.put(k[("b1", "wheels")], b"cmd")

        want_loc = {k[("b1", "imu")], k[("b1", "wheels")]}
        want_nav = {k[("b1", "pose")], k[("b1", "ir")]}
        assert _send_until(
            send_round,
            lambda: (
                at_loc.key_set() == want_loc
                and at_nav.key_set() == want_nav
                and bool(at_robot.samples)
                and k[("b1", "gps")] in at_viewer.key_set()
                and k[("b1", "wheels")] in at_viewer.key_set()
            ),
        )
        time.sleep(0.3)
        assert at_loc.key_set() == want_loc and at_nav.key_set() == want_nav
        # a subscription wider than allowed is denied whole (not narrowed to b1's gps)
        assert at_wide.samples == []
        assert k[("b1", "gps")] in at_viewer.key_set()
        assert {p for _, p in at_robot.samples} == {b"cmd"}
        seen = at_viewer.key_set()
        assert not any("/b2/" in key for key in seen), seen
        assert k[("b1", "goal")] not in seen and k[("b1", "wheels")] in seen
        for s in subs:
            s.undeclare()
