"""Counting splits of the locked worker's track (issue 14): her detections on another track are a
split, unless the tracker merges that young track back into hers in time (the lock never left it)."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from agribot.core.contracts import Decision
from agribot.core.vocabulary import Mode
from agribot.mission import parse_mission
from agribot.perception.tracking import REJOIN_BLIND, REJOIN_YOUNG
from agribot.report.recorder import Recorder
from agribot.sim.simulator import Simulator

ONE = """name: one
duration: 10
workers:
  - id: ana
    pose: [4.0, 0.0, 3.14159]
    script: [{stand: 10}]
"""


class FakeTracker:
    """The parts of PersonTracker the split count reads."""

    def __init__(self) -> None:
        self.tracks: dict[int, SimpleNamespace] = {}
        self.rejoined: list[tuple[int, int]] = []

    def confirmed(self) -> list[SimpleNamespace]:
        return list(self.tracks.values())


def _track(tid: int, born: float, seen: float, first_look: float | None) -> SimpleNamespace:
    return SimpleNamespace(id=tid, born=born, last_seen=seen, last_person=0, first_look=first_look)


def _run(merge_at: float | None, until: float, blind: bool = False) -> Recorder:
    """She is seen on a new track 2 from t = 1 s (her clothes from the start, or never with
    ``blind``) until the tracker merges it into her track 1 at ``merge_at``, or ``until``."""
    mission = parse_mission(ONE)
    rec = Recorder(mission, Simulator(mission))
    tracker = FakeTracker()
    tracker.tracks[1] = _track(1, 0.0, 0.0, 0.0)
    lock = Decision(0.0, 1, "lock", "left_hand_wave", True, "", Mode.IDLE, Mode.LOCKED)
    rec.count_locked_splits(0.0, tracker, 1, [lock])
    born = 1.0
    for k in range(round((until - born) / 0.1) + 1):
        t = round(born + 0.1 * k, 6)
        tracker.rejoined = []
        if merge_at is not None and t >= merge_at:
            if 2 in tracker.tracks:
                del tracker.tracks[2]
                tracker.rejoined = [(1, 2)]
            tracker.tracks[1].last_seen = t
        else:
            young = _track(2, born, t, None if blind else born)
            tracker.tracks.setdefault(2, young).last_seen = t  # she is seen on track 2 only
        rec.count_locked_splits(t, tracker, 1, [])
    rec.finish()
    return rec


def test_a_young_track_merged_back_into_hers_is_healed_not_a_split() -> None:
    rec = _run(merge_at=1.7, until=3.0)
    assert rec.locked_splits == 0 and rec.locked_splits_healed == 1


@pytest.mark.parametrize("until", [1.0 + REJOIN_YOUNG + 0.5, 1.8])
def test_her_detections_staying_on_another_track_are_a_split(until: float) -> None:
    """Past the tracker's merge window, or still apart when the run ends."""
    rec = _run(merge_at=None, until=until)
    assert rec.locked_splits == 1 and rec.locked_splits_healed == 0


def test_a_track_whose_clothes_were_never_seen_stays_pending_until_merged() -> None:
    """Eval seed 126207: back from navigation she stands hidden to the chest behind a row, her head
    alone seen -- no clothing descriptor. Her new track may still be merged once her clothes show
    (``rejoin_eligible``), so it is pending, not a split, for up to ``REJOIN_BLIND``."""
    rec = _run(merge_at=1.0 + 4 * REJOIN_YOUNG, until=1.0 + 5 * REJOIN_YOUNG, blind=True)
    assert rec.locked_splits == 0 and rec.locked_splits_healed == 1
    rec = _run(merge_at=None, until=1.0 + REJOIN_BLIND + 1.0, blind=True)
    assert rec.locked_splits == 1 and rec.locked_splits_healed == 0
