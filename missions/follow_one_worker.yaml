# Seed 002 scenario 1: one worker locks the robot, has it follow, pauses it, calls it
# again with "come", then unlocks it.
name: follow_one_worker
description: lock, follow, pause, come, unlock (seed 002 scenario 1)
seed: 1
duration: 70
world:
  size: [40, 12]
  rows:
    - {from: [0, 2], to: [40, 2], width: 0.8, height: 1.4}
    - {from: [0, 5], to: [40, 5], width: 0.8, height: 1.4}
robot:
  # Pitched only 10 deg down so hands raised above the head stay in the image at 2-4 m
  # (at the default 20 deg the top of the image is at ~1.8 m until 4 m away).
  camera: {pitch_deg: 10}
  pose: [1.0, 3.5, 0.0]
workers:
  - id: ana
    height: 1.65
    pose: [4.5, 3.5, 3.14159]          # facing the robot
    script:
      - {at: 2, gesture: left_hand_wave}   # lock
      - {gesture: left_hand_come}          # follow
      - {turn: 0}
      - {walk_to: [14, 3.5], speed: 0.6}
      - {turn: robot}
      - {gesture: left_fist}               # pause
      - {turn: 0}
      - {walk_to: [18, 3.5], speed: 0.6}    # 5-6 m from the paused robot: the open-set recogniser
                                              # (2026-12-15) misses a beckon at 8-10 m (the forearm is a
                                              # few pixels there; its calibrated far rule wants 10 windows)
      - {turn: robot}
      - {gesture: left_hand_come, for: 3.0}   # follow again: she beckons until the robot moves; a 2 s
                                              # beckon read as come for only 0.2 s, under the gate's 0.3 s hold
      - {turn: 0}
      - {walk_to: [25, 3.5], speed: 0.6}
      - {turn: robot}
      - {gesture: left_hand_raise}         # unlock
      - {stand: 10}
recognisers: {gesture: neural, activity: neural}
expect:
  - {locked: ana, at: 6}
  - {mode: follow, at: 12}
  - {mode: pause, at: 32}
  - {mode: follow, at: 45}             # the second come
  - {mode: idle, at: 55}               # unlocked by her raise (not by losing her track)
  - {mode: idle, at: 68}
  - {min_gap: 0.5}
  - {no_collision: true}
  - {ignored_commands_from_others: true}
