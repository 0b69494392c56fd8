# Seed 002 two-person pilot: while ana holds the lock, ben's gestures are ignored (and
# logged as ignored); once ana unlocks, ben locks the robot and has it follow him. (Ben's
# emergency stop would be obeyed: anyone may stop the robot, see missions/anyone_stops.yaml.)
name: two_workers
description: a second worker's gestures are ignored while the first is locked
seed: 3
duration: 60
world:
  size: [30, 14]
robot:
  # Pitched only 10 deg down so hands raised above the head stay in the image at 2-4 m
  # (at the default 20 deg the top of the image is at ~1.8 m until 4 m away).
  camera: {pitch_deg: 10}
  pose: [2.0, 5.0, 0.0]
workers:
  - id: ana
    height: 1.62
    pose: [5.5, 4.2, 3.14159]
    script:
      - {at: 2, gesture: left_hand_wave}       # ana locks
      - {at: 24, gesture: left_hand_raise}     # ana unlocks
      - {stand: 40}
  - id: ben
    height: 1.80
    build: 1.1
    pose: [6.0, 6.4, 3.14159]
    script:
      - {at: 8, gesture: left_hand_come}       # ignored: ben is not locked
      - {at: 12, gesture: right_hand_wave}     # ignored
      - {at: 16, gesture: left_fist}           # ignored
      - {at: 30, gesture: left_hand_wave}      # ben locks
      - {gesture: left_hand_come}              # follow ben
      - {turn: 0}
      - {walk_to: [14, 6.4], speed: 0.6}
      - {stand: 20}
recognisers: {gesture: neural, activity: neural}
expect:
  - {locked: ana, at: 6}
  - {mode: locked, at: 20}
  - {locked: null, at: 28}
  - {locked: ben, at: 34}
  - {mode: follow, at: 40}
  - {ignored_commands_from_others: true}
  - {min_gap: 0.5}
  - {no_collision: true}
