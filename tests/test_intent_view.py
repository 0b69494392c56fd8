"""Gesture attempts outside the image are told apart: they measure the lens, not the recognisers."""

from __future__ import annotations

from agribot.mission import parse_mission
from agribot.report.intent import gesture_figures
from agribot.runtime import MissionRunner

# Nobody is locked, so both lock waves are meant. Ben waves from 1 m beside the robot, far outside
# the camera's view (about 28 deg either side at fx 600 px); ana waves 4 m ahead of it.
TWO_LOCKS = """name: two_locks
seed: 3
duration: 12
robot: {pose: [2.0, 5.0, 0.0], camera: {pitch_deg: 10, fx: 600, fy: 600}}
workers:
  - id: ben
    pose: [3.0, 7.5, 3.14159]
    script:
      - {at: 1, gesture: left_hand_wave}
      - {stand: 20}
  - id: ana
    pose: [6.0, 5.0, 3.14159]
    script:
      - {at: 6, gesture: left_hand_wave}
      - {stand: 20}
recognisers: {gesture: oracle, activity: oracle}
"""


def test_a_wave_outside_the_image_is_an_attempt_but_not_one_in_view() -> None:
    runner = MissionRunner(parse_mission(TWO_LOCKS))
    rec = runner.run()
    assert [(w, seen) for (w, _), seen in rec.arms_in_view.items()] == [("ben", False), ("ana", True)]
    lock = gesture_figures(rec)["by_command"]["lock"]
    assert (lock["attempts"], lock["obeyed"], lock["in_view"], lock["obeyed_in_view"]) == (2, 1, 1, 1)
    assert lock["share"] == 0.5 and lock["share_in_view"] == 1.0
