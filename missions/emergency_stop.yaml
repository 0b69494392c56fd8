# The locked worker signals an emergency stop (both hands waved) while the robot is close.
# The robot halts, backs away to restore clearance, ignores every later gesture (latched)
# and only resumes service after the deliberate reset: an operator event at the robot.
name: emergency_stop
description: both-hands wave latches the emergency stop; only the operator reset clears it
seed: 11
duration: 60
world:
  size: [30, 10]
  rows:
    - {from: [0, 2], to: [30, 2], width: 0.8, height: 1.4}
    - {from: [0, 5], to: [30, 5], width: 0.8, height: 1.4}
robot:
  pose: [4.0, 3.5, 0.0]
  operator:
    - {at: 45, reset_estop: true}               # the deliberate reset (README: Safety)
workers:
  - id: ana
    height: 1.68
    pose: [7.0, 3.5, 3.14159]
    script:
      - {at: 2, gesture: left_hand_wave}        # lock
      - {gesture: left_hand_come}               # follow: the robot closes in
      - {stand: 3}
      - {at: 14, gesture: both_hands_wave}      # EMERGENCY STOP
      - {at: 22, gesture: left_hand_come}       # ignored: latched
      - {at: 30, gesture: left_hand_raise}      # ignored: latched
      - {stand: 30}
recognisers: {gesture: neural, activity: neural}
expect:
  - {mode: follow, at: 10}
  - {mode: emergency_stop, at: 20}
  - {mode: emergency_stop, at: 40}
  - {mode: idle, at: 50}
  - {min_gap: 0.3}
  - {no_collision: true}
  - {ignored_commands_from_others: true}
