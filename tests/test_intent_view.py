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


def test_a_wave_behind_foliage_taller_than_her_is_not_one_in_view() -> None:
    # the same two waves, with foliage 2 m tall between the robot and ana: the image frames her
    # arms, but every joint of hers is hidden, so her wave measures the field, not the recognisers
    hidden = TWO_LOCKS.replace("recognisers:", "world:\n  occlusion_zones:\n"
                               "    - {center: [4.5, 5.0], size: [0.6, 3.0], height: 2.0}\nrecognisers:")
    rec = MissionRunner(parse_mission(hidden)).run()
    assert [(w, seen) for (w, _), seen in rec.arms_in_view.items()] == [("ben", False), ("ana", False)]
    lock = gesture_figures(rec)["by_command"]["lock"]
    assert (lock["attempts"], lock["obeyed"], lock["in_view"]) == (2, 0, 0)
