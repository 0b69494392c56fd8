# Stopping is always allowed: ana is locked and the robot follows her; ben, who never locked
# it, waves both hands. The robot stops at once (logged with who gave it) and latches the
# emergency stop; ben's later "come" is ignored like every gesture in the latch, and only the
# operator's deliberate reset clears it. Every other command stays ana's alone.
name: anyone_stops
description: a bystander's both-hands wave stops the robot; his other gestures are ignored
seed: 5
duration: 50
world:
  size: [30, 14]
robot:
  camera: {pitch_deg: 10}  # raised hands stay in the image at 2-4 m
  pose: [2.0, 5.0, 0.0]
  operator:
    - {at: 40, reset_estop: true}
workers:
  - id: ana
    height: 1.62
    pose: [5.5, 4.2, 3.14159]
    script:
      - {at: 2, gesture: left_hand_wave}       # ana locks
      - {gesture: left_hand_come, for: 3}      # follow ana
      - {stand: 40}
  - id: ben
    height: 1.80
    build: 1.1
    pose: [9.5, 3.0, 3.14159]
    script:
      - {at: 12, gesture: left_hand_come}      # ignored: ben is not locked
      - {at: 18, gesture: both_hands_wave}     # EMERGENCY STOP from a bystander: obeyed
      - {at: 26, gesture: left_hand_come}      # ignored: latched
      - {stand: 20}
recognisers: {gesture: neural, activity: neural}
expect:
  - {locked: ana, at: 6}
  - {mode: follow, at: 15}
  - {mode: emergency_stop, at: 22}
  - {mode: emergency_stop, at: 38}
  - {mode: idle, at: 45}
  - {ignored_commands_from_others: true}
  - {min_gap: 0.4}  # ana standing still is read as loading (issue 14): the robot closes to the loading gap
  - {no_collision: true}
