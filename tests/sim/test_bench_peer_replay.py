"""benchmarks/bench_peer_replay.py: the in-process A/B replays what the plain replay does."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from pfoa.peers import Peer

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))

import bench_peer_replay as bpr  # benchmarks/ is not a package: on the path above

ROOT = Path(__file__).resolve().parents[2]


def test_the_pair_replay_gives_both_trees_the_plain_replays_digest(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """This tree against a renamed copy of itself: round by round and step by step in turn,
    each tree's commands hash to the plain replay's digest (the same planners, the same
    inputs, the peers made again as the copy's classes), and the summary says so."""
    _, calls, made = bpr.record("soccer-22", 0.3)
    ids = sorted(calls)[:3]
    _, want = bpr.replay(calls, made, ids)
    from bench_planner import _other_pfoa

    other = _other_pfoa(ROOT)
    peer = next(c[4] for c in calls[ids[0]] if c[4])[0]
    moved = bpr.as_other((peer, [peer]), other)
    assert type(moved[0]) is other.peers.Peer and type(moved[1][0]) is other.peers.Peer
    assert moved[0] == other.peers.Peer(*(getattr(peer, f) for f in Peer.__dataclass_fields__))
    theirs = {r: [(*c[:4], bpr.as_other(c[4], other)) for c in cs] for r, cs in calls.items()}
    factories = (bpr.default_planner_factory, bpr.other_factory(other))
    for interleave in (False, True):
        for flip in (False, True):
            (a, da), (b, db) = bpr.replay_pair(
                (calls, theirs), made, ids, factories, interleave, flip
            )
            assert (da, db) == (want, want) and a > 0.0 and b > 0.0
    bpr.inproc(ROOT, calls, made, ids, 2, True)
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 3 and out[0].startswith("# round 1: this ")
    assert f"sha256 this {want[:16]}, other {want[:16]} (the same)" in out[-1]
