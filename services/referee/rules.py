"""Pure referee logic: rules, events, deterministic ids and the score table (no I/O, no Zenoh).

The rules (docs/referee.md):

* **arrival** — the first ``truth`` tick at which a robot's centre is within
  ``arrival_tolerance_m`` of its goal; scored with that tick's time;
* **robot–robot contact** (RoboCup SSL "crashing"): ``rel_speed_mps`` of a contact *begin* is the
  relative velocity projected on the centre line (closing speed, computed by the simulator from
  true state).  ``> crash_speed_mps`` → a **foul** for the faster robot (larger |v| at begin); if
  additionally the two speeds differ by ``< both_fault_speed_diff_mps`` → a foul for **both**;
  otherwise (``≤ crash_speed_mps``) a plain **contact**;
* **robot–obstacle contact** (``"wall"`` or ``"obstacle:<n>"``): a **collision** with its impact
  speed (the closing speed at begin).

Contact *end* events score nothing.  Every event's id is a hash of the match id and its *source*
(``contact:<seq>``, ``arrival:<robot>``), so a replayed or duplicated message yields the same id
and is counted once.  The score table is a pure function of the set of events (summed in a
canonical order), so any two runs that saw the same events print the same scores.
"""

from __future__ import annotations

import hashlib
import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

from pfoa.geometry import has_arrived

__all__ = [
    "ArrivalRule",
    "EventKind",
    "RefereeEvent",
    "RefereeRules",
    "RefereeState",
    "RobotScore",
    "ScoreWeights",
    "Scoreboard",
    "TeamScore",
    "classify_contact",
    "detect_arrivals",
    "event_id",
    "format_score_reply",
    "format_scoreboard",
    "is_static",
    "score_events",
    "scoreboard_from_reply",
    "team_of",
]

EventKind = Literal["arrival", "foul", "contact", "collision"]

_BLUE = re.compile(r"^b\d+$")
_YELLOW = re.compile(r"^y\d+$")


@dataclass(frozen=True)
class RefereeRules:
    """Rule thresholds; the inequalities are strict (docs/referee.md)."""

    arrival_tolerance_m: float = 0.15
    crash_speed_mps: float = 1.5  # projected relative speed above which a contact is a foul
    both_fault_speed_diff_mps: float = 0.3  # speed difference below which both are at fault

    def __post_init__(self) -> None:
        for name in ("arrival_tolerance_m", "crash_speed_mps", "both_fault_speed_diff_mps"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be finite and ≥ 0, not {v!r}")


@dataclass(frozen=True)
class ScoreWeights:
    """Points per event (docs/referee.md "Score").

    robot points = Σ arrivals    max(arrival_min_points,
                                     arrival_points − arrival_time_penalty_per_s·t)
                 + Σ fouls at fault  foul_points
                 + Σ contacts        contact_points
                 + Σ collisions      collision_points + collision_points_per_mps·impact_speed_mps
    team points  = Σ over the team's robots.
    """

    arrival_points: float = 100.0
    arrival_time_penalty_per_s: float = 1.0
    arrival_min_points: float = 10.0
    foul_points: float = -30.0
    contact_points: float = -5.0
    collision_points: float = -10.0
    collision_points_per_mps: float = -10.0

    def arrival(self, time_s: float) -> float:
        return max(
            self.arrival_min_points, self.arrival_points - self.arrival_time_penalty_per_s * time_s
        )

    def collision(self, impact_speed_mps: float) -> float:
        return self.collision_points + self.collision_points_per_mps * impact_speed_mps


@dataclass(frozen=True)
class ArrivalRule:
    """A robot's goal (x, y) in metres."""

    robot: str
    x_m: float
    y_m: float


@dataclass(frozen=True)
class RefereeEvent:
    """A scored event; ``to_msg`` gives the ``referee_event`` message (docs/messages.md)."""

    id: str
    match_id: str
    tick: int
    time_s: float
    kind: EventKind
    robots: tuple[str, ...]
    details: Mapping[str, Any] = field(default_factory=dict)

    @property
    def source(self) -> str:
        return str(self.details.get("source", ""))

    def to_msg(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "match_id": self.match_id,
            "tick": self.tick,
            "time_s": self.time_s,
            "kind": self.kind,
            "robots": list(self.robots),
            "details": dict(self.details),
        }

    @classmethod
    def from_msg(cls, msg: Mapping[str, Any]) -> RefereeEvent:
        return cls(
            id=str(msg["id"]),
            match_id=str(msg["match_id"]),
            tick=int(msg["tick"]),
            time_s=float(msg["time_s"]),
            kind=msg["kind"],
            robots=tuple(str(r) for r in msg["robots"]),
            details=dict(msg.get("details") or {}),
        )


def event_id(match_id: str, source: str) -> str:
    """Deterministic id of the event that ``source`` produced in ``match_id``."""
    digest = hashlib.sha256(f"{match_id}\x1f{source}".encode()).hexdigest()[:24]
    return f"{source.split(':', 1)[0]}-{digest}"


def is_static(name: str) -> bool:
    """True for the simulator's static shapes (walls and obstacles), False for robots."""
    return name == "wall" or name.startswith("obstacle:")


def team_of(robot: str, teams: Mapping[str, str] | None = None) -> str:
    """The robot's team: from ``teams`` if listed, else by id (``b<n>`` blue, ``y<n>`` yellow)."""
    if teams and robot in teams:
        return teams[robot]
    if _BLUE.match(robot):
        return "blue"
    if _YELLOW.match(robot):
        return "yellow"
    return "none"


def _speed(v: Sequence[float]) -> float:
    return math.hypot(float(v[0]), float(v[1]))


def classify_contact(
    contact: Mapping[str, Any], match_id: str, rules: RefereeRules
) -> RefereeEvent | None:
    """One contact event (docs/messages.md) → a referee event; None for an *end* or two statics."""
    if contact.get("kind") != "begin":
        return None
    a, b = str(contact["a"]), str(contact["b"])
    va, vb = list(contact["va_mps"]), list(contact["vb_mps"])
    if is_static(a) and is_static(b):
        return None
    if is_static(a):  # the robot goes first
        a, b, va, vb = b, a, vb, va
    seq = int(contact["seq"])
    source = f"contact:{seq}"
    rel = float(contact["rel_speed_mps"])
    common: dict[str, Any] = {
        "source": source,
        "seq": seq,
        "rel_speed_mps": rel,
        "impulse_ns": float(contact.get("impulse_ns", 0.0)),
    }
    tick, time_s = int(contact["tick"]), float(contact["time_s"])
    eid = event_id(match_id, source)
    if is_static(b):
        details = {**common, "with": b, "impact_speed_mps": rel}
        return RefereeEvent(eid, match_id, tick, time_s, "collision", (a,), details)
    sa, sb = _speed(va), _speed(vb)
    common.update(speed_a_mps=sa, speed_b_mps=sb, speed_diff_mps=abs(sa - sb))
    if rel > rules.crash_speed_mps:
        if abs(sa - sb) < rules.both_fault_speed_diff_mps:
            at_fault = [a, b]
        else:
            at_fault = [a] if sa > sb else [b]
        details = {**common, "at_fault": at_fault}
        return RefereeEvent(eid, match_id, tick, time_s, "foul", (a, b), details)
    return RefereeEvent(eid, match_id, tick, time_s, "contact", (a, b), {**common, "at_fault": []})


def detect_arrivals(
    truth: Mapping[str, Any],
    goals: Mapping[str, tuple[float, float]],
    arrived: Iterable[str],
    match_id: str,
    rules: RefereeRules,
) -> list[RefereeEvent]:
    """Arrival events for robots of this ``truth`` tick that are within tolerance and new."""
    done = set(arrived)
    tick, time_s = int(truth["tick"]), float(truth["time_s"])
    out: list[RefereeEvent] = []
    for r in truth["robots"]:
        rid = str(r["id"])
        if rid in done or rid not in goals:
            continue
        gx, gy = goals[rid]
        x, y = float(r["x_m"]), float(r["y_m"])
        if has_arrived(x, y, (gx, gy), rules.arrival_tolerance_m):
            dist = math.hypot(x - gx, y - gy)
            source = f"arrival:{rid}"
            details = {"source": source, "distance_m": dist, "goal_m": [gx, gy]}
            out.append(
                RefereeEvent(
                    event_id(match_id, source), match_id, tick, time_s, "arrival", (rid,), details
                )
            )
            done.add(rid)
    return out


# ----------------------------------------------------------------------------- score table


@dataclass(frozen=True)
class RobotScore:
    robot: str
    team: str
    arrived: bool
    arrival_time_s: float | None
    fouls: int  # fouls this robot was at fault for
    fouled: int  # fouls against it (the other robot at fault)
    contacts: int
    collisions: int
    max_impact_mps: float
    points: float


@dataclass(frozen=True)
class TeamScore:
    team: str
    robots: tuple[str, ...]
    arrivals: int
    fouls: int
    contacts: int
    collisions: int
    points: float


@dataclass(frozen=True)
class Scoreboard:
    match_id: str
    robots: tuple[RobotScore, ...]
    teams: tuple[TeamScore, ...]
    events: int
    counts: Mapping[str, int]  # events per kind

    def to_dict(self) -> dict[str, Any]:
        return {
            "match_id": self.match_id,
            "events": self.events,
            "counts": dict(self.counts),
            "robots": [dict(vars(r)) for r in self.robots],
            "teams": [{**vars(t), "robots": list(t.robots)} for t in self.teams],
        }


@dataclass
class _Acc:
    arrived: bool = False
    arrival_time_s: float | None = None
    fouls: int = 0
    fouled: int = 0
    contacts: int = 0
    collisions: int = 0
    max_impact_mps: float = 0.0
    points: float = 0.0


def _canonical(ev: RefereeEvent) -> tuple[int, str, str]:
    # the source is match-independent, so two matches with the same events sum identically
    return (ev.tick, ev.source, ev.id)


def score_events(
    match_id: str,
    events: Iterable[RefereeEvent],
    weights: ScoreWeights,
    *,
    robots: Iterable[str] = (),
    teams: Mapping[str, str] | None = None,
) -> Scoreboard:
    """The score table of ``events`` (each id counted once); ``robots`` are listed even if idle."""
    unique: dict[str, RefereeEvent] = {}
    for ev in events:
        unique.setdefault(ev.id, ev)
    ordered = sorted(unique.values(), key=_canonical)
    acc: dict[str, _Acc] = {r: _Acc() for r in robots}
    counts = {"arrival": 0, "foul": 0, "contact": 0, "collision": 0}
    for ev in ordered:
        counts[ev.kind] = counts.get(ev.kind, 0) + 1
        for r in ev.robots:
            acc.setdefault(r, _Acc())
        if ev.kind == "arrival":
            s = acc[ev.robots[0]]
            if not s.arrived:
                s.arrived, s.arrival_time_s = True, ev.time_s
                s.points += weights.arrival(ev.time_s)
        elif ev.kind == "foul":
            at_fault = [str(r) for r in ev.details.get("at_fault", ())]
            for r in ev.robots:
                if r in at_fault:
                    acc[r].fouls += 1
                    acc[r].points += weights.foul_points
                else:
                    acc[r].fouled += 1
        elif ev.kind == "contact":
            for r in ev.robots:
                acc[r].contacts += 1
                acc[r].points += weights.contact_points
        elif ev.kind == "collision":
            impact = float(ev.details.get("impact_speed_mps", 0.0))
            s = acc[ev.robots[0]]
            s.collisions += 1
            s.max_impact_mps = max(s.max_impact_mps, impact)
            s.points += weights.collision(impact)
    robot_rows = tuple(
        RobotScore(
            r,
            team_of(r, teams),
            a.arrived,
            a.arrival_time_s,
            a.fouls,
            a.fouled,
            a.contacts,
            a.collisions,
            a.max_impact_mps,
            a.points,
        )
        for r, a in sorted(acc.items())
    )
    by_team: dict[str, list[RobotScore]] = {}
    for row in robot_rows:
        by_team.setdefault(row.team, []).append(row)
    team_rows = tuple(
        TeamScore(
            team,
            tuple(r.robot for r in rows),
            sum(r.arrived for r in rows),
            sum(r.fouls for r in rows),
            sum(r.contacts for r in rows),
            sum(r.collisions for r in rows),
            math.fsum(r.points for r in rows),
        )
        for team, rows in sorted(by_team.items())
    )
    return Scoreboard(match_id, robot_rows, team_rows, len(ordered), counts)


def scoreboard_from_reply(msg: Mapping[str, Any]) -> Scoreboard:
    """The Scoreboard of a decoded ``referee_score`` reply (as the service sends it)."""
    robots = tuple(
        RobotScore(
            robot=str(r["robot"]),
            team=str(r["team"]),
            arrived=bool(r["arrived"]),
            arrival_time_s=None if r["arrival_time_s"] is None else float(r["arrival_time_s"]),
            fouls=int(r["fouls"]),
            fouled=int(r["fouled"]),
            contacts=int(r["contacts"]),
            collisions=int(r["collisions"]),
            max_impact_mps=float(r["max_impact_mps"]),
            points=float(r["points"]),
        )
        for _, r in sorted(dict(msg.get("robots") or {}).items())
    )
    teams = tuple(
        TeamScore(
            team=str(t["team"]),
            robots=tuple(t["robots"]),
            arrivals=int(t["arrivals"]),
            fouls=int(t["fouls"]),
            contacts=int(t["contacts"]),
            collisions=int(t["collisions"]),
            points=float(t["points"]),
        )
        for _, t in sorted(dict(msg.get("team_table") or {}).items())
    )
    return Scoreboard(
        str(msg["match_id"]),
        robots,
        teams,
        int(msg.get("events", 0)),
        dict(msg.get("counts") or {}),
    )


def format_score_reply(msg: Mapping[str, Any]) -> str:
    """``format_scoreboard`` of a decoded ``referee_score`` reply (what the match runner prints)."""
    return format_scoreboard(scoreboard_from_reply(msg))


def format_scoreboard(board: Scoreboard) -> str:
    """The end-of-match scoreboard as a plain text table (what ``pfoa-soccer run`` prints)."""
    c = board.counts
    lines = [
        f"Scoreboard — match {board.match_id}: {board.events} events "
        f"({c.get('arrival', 0)} arrivals, {c.get('foul', 0)} fouls, "
        f"{c.get('contact', 0)} contacts, {c.get('collision', 0)} collisions)",
        "",
        f"{'robot':<10} {'team':<7} {'arrived':>8} {'time_s':>8} {'fouls':>6} {'fouled':>7} "
        f"{'contacts':>9} {'collisions':>11} {'max_impact':>11} {'points':>9}",
    ]
    for r in board.robots:
        when = f"{r.arrival_time_s:.2f}" if r.arrival_time_s is not None else "-"
        lines.append(
            f"{r.robot:<10} {r.team:<7} {'yes' if r.arrived else 'no':>8} {when:>8} {r.fouls:>6} "
            f"{r.fouled:>7} {r.contacts:>9} {r.collisions:>11} {r.max_impact_mps:>11.2f} "
            f"{r.points:>9.2f}"
        )
    lines += [
        "",
        f"{'team':<10} {'robots':>7} {'arrivals':>9} {'fouls':>6} {'contacts':>9} "
        f"{'collisions':>11} {'points':>9}",
    ]
    for t in board.teams:
        lines.append(
            f"{t.team:<10} {len(t.robots):>7} {t.arrivals:>9} {t.fouls:>6} {t.contacts:>9} "
            f"{t.collisions:>11} {t.points:>9.2f}"
        )
    return "\n".join(lines)


# ----------------------------------------------------------------------------- running state


class RefereeState:
    """The referee of one match, fed decoded ``truth`` and ``contacts`` messages (no I/O).

    ``on_truth``/``on_contacts`` return only *new* events (not already in ``events``);
    ``truth_tick`` is the last processed tick (older or equal ticks are ignored, so truth must be
    fed in tick order — the service fills gaps from the simulator's log first); ``contact_seq`` is
    the highest contact seq seen.
    """

    def __init__(
        self,
        match_id: str,
        goals: Mapping[str, tuple[float, float]],
        rules: RefereeRules,
        weights: ScoreWeights,
        teams: Mapping[str, str] | None = None,
        *,
        events: Iterable[RefereeEvent] = (),
        truth_tick: int = -1,
        contact_seq: int = -1,
        robots: Iterable[str] = (),
    ) -> None:
        self.match_id = match_id
        self.goals = dict(goals)
        self.rules = rules
        self.weights = weights
        self.teams = dict(teams or {})
        self.events: dict[str, RefereeEvent] = {}
        self.arrived: set[str] = set()
        self.robots: set[str] = set(robots) | set(self.goals)
        self.truth_tick = truth_tick
        self.contact_seq = contact_seq
        self.duplicates = 0  # events seen again (replays, duplicates): not counted
        for ev in events:
            self.add(ev)

    def add(self, ev: RefereeEvent) -> bool:
        """Record an event; False if its id is already known."""
        if ev.id in self.events:
            return False
        self.events[ev.id] = ev
        self.robots.update(ev.robots)
        if ev.kind == "arrival":
            self.arrived.add(ev.robots[0])
        return True

    def on_truth(self, truth: Mapping[str, Any]) -> list[RefereeEvent]:
        tick = int(truth["tick"])
        if tick <= self.truth_tick:
            return []
        self.truth_tick = tick
        self.robots.update(str(r["id"]) for r in truth["robots"])
        new = [
            ev
            for ev in detect_arrivals(truth, self.goals, self.arrived, self.match_id, self.rules)
            if self.add(ev)
        ]
        return new

    def on_contacts(self, contacts: Mapping[str, Any]) -> list[RefereeEvent]:
        new: list[RefereeEvent] = []
        for c in sorted(contacts["events"], key=lambda e: int(e["seq"])):
            self.contact_seq = max(self.contact_seq, int(c["seq"]))
            ev = classify_contact(c, self.match_id, self.rules)
            if ev is None:
                continue
            if self.add(ev):
                new.append(ev)
            else:
                self.duplicates += 1
        return new

    def scoreboard(self) -> Scoreboard:
        return score_events(
            self.match_id,
            self.events.values(),
            self.weights,
            robots=self.robots,
            teams=self.teams,
        )
