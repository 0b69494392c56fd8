# Seed 002 scenario 2: the locked worker sends the robot to a predefined site by GPS
# (right-hand wave), walks over, and unlocks it there (left-hand raise).
# Locked and waiting (before setting off, on arrival) the robot turns in place to face her,
# so both her arms are inside the camera image when she gestures. Until about 53 s the robot is
# still turning (150 degrees at 0.5 rad/s after arriving at 46.6 s; it slows to the near-people
# speed a little before the near radius as it passes her, smoothing.plan_gap_margin) and she is out
# of view or seems to move across it: a raise at 45 s went unseen (the earlier shipped recogniser
# passed this mission only because it lost her track then), and one at 50 s while it turned.
name: gps_navigate
description: lock, navigate by GPS to a site, unlock on arrival
seed: 5
duration: 90
world:
  origin: {lat: 39.3621, lon: 22.9420}
  size: [40, 20]
  rows:
    - {from: [8, 2], to: [36, 2], width: 0.8, height: 1.8}
    - {from: [8, 12], to: [36, 12], width: 0.8, height: 1.8}
  sites:
    crate_stack: {lat: 39.3621630, lon: 22.9423133}   # (27.0, 7.0) m, between the rows
robot:
  pose: [3.0, 7.0, 0.0]
navigation: {site: crate_stack}
workers:
  - id: ana
    height: 1.70
    pose: [6.5, 8.5, 3.14159]
    script:
      - {at: 2, gesture: left_hand_wave}        # lock
      - {gesture: right_hand_wave}              # navigate to crate_stack
      - {stand: 3}
      - {walk_to: [22, 9.0], speed: 0.9}
      - {turn: robot}
      - {at: 54, gesture: left_hand_raise}      # unlock, once the robot has arrived (46.6 s) and turned to her (52.8 s)
      - {stand: 30}
expect:
  - {locked: ana, at: 5}
  - {mode: navigate, at: 10}
  - {reached: crate_stack, within: 50}
  - {mode: idle, at: 58}               # unlocked by her raise (not by losing her track)
  - {mode: idle, at: 85}
  - {min_gap: 0.5}
  - {no_collision: true}
