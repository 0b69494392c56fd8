# Seed 002 §2.3: right-hand wave -> GPS navigation to the site round a pallet stack; at the
# site the robot turns to face the locked worker, whose right fist sends it back to where
# autonomous navigation was first activated, by the same planner.
name: navigate_and_return
description: navigate round obstacles to a site, then return to the navigation start
seed: 41
duration: 120
world:
  origin: {lat: 39.3621, lon: 22.9420}
  size: [36, 20]
  obstacles:
    - {center: [15.0, 10.0], size: [3.0, 4.0], height: 1.5}     # pallet stack on the straight line
    - {center: [22.0, 6.0], size: [2.0, 2.0], height: 1.0}
  rows:
    - {from: [4, 2], to: [32, 2], width: 0.8, height: 1.8}
    - {from: [4, 17], to: [32, 17], width: 0.8, height: 1.8}
  sites:
    depot: {lat: 39.3621901, lon: 22.9423249}   # (28.0, 10.0) m
robot:
  pose: [5.0, 10.0, 0.0]
navigation: {site: depot}
workers:
  - id: ana
    height: 1.64
    pose: [8.5, 11.0, 3.14159]
    script:
      - {at: 2, gesture: left_hand_wave}     # lock
      - {gesture: right_hand_wave}           # navigate to depot
      - {walk_to: [10.0, 15.5], speed: 1.0}  # out of the way, ahead of the robot
      - {walk_to: [31.5, 12.5], speed: 0.8}  # walks on ahead and waits beyond the depot
      - {turn: robot}
      - {at: 55, gesture: right_fist}        # return to where navigation began
      - {stand: 60}
expect:
  - {locked: ana, at: 5}
  - {mode: navigate, at: 10}
  - {reached: depot, within: 50}
  - {mode: return, at: 60}
  - {reached: nav_start, within: 110}
  - {mode: locked, at: 115}
  - {min_gap: 0.5}
  - {no_collision: true}
