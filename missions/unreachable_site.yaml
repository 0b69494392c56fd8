# Seed 002: "an unreachable navigation goal halts and waits for the locked person". The site
# lies inside a closed pen of pallets; the planner finds no collision-free route, the robot
# halts (the event log says why) and waits, locked. A second attempt fails the same way; then
# the worker has it follow her instead: it resumes on her command.
name: unreachable_site
description: a site enclosed by obstacles -> halt, log why, wait; resume on the next command
seed: 31
duration: 40
world:
  origin: {lat: 39.3621, lon: 22.9420}
  size: [30, 20]
  obstacles:                                 # a closed 4 m x 4 m pen round (20, 10)
    - {center: [20.0, 12.25], size: [5.0, 0.5], height: 1.2}
    - {center: [20.0, 7.75], size: [5.0, 0.5], height: 1.2}
    - {center: [17.75, 10.0], size: [0.5, 4.0], height: 1.2}
    - {center: [22.25, 10.0], size: [0.5, 4.0], height: 1.2}
  sites:
    pen: {lat: 39.3621901, lon: 22.9422321}  # (20.0, 10.0) m, inside the pen
robot:
  # A wide-angle lens (fx = fy = 420 px: 75 x 60 deg, a D455-class RGB-D camera): with the
  # default 69 x 42 deg lens pitched 20 deg down, ana's waving hand leaves the top of the
  # image at 3.7 m and the neural recogniser reads the wave as a raised hand.
  camera: {fx: 420, fy: 420}
  pose: [5.0, 10.0, 0.0]
navigation: {site: pen}
workers:
  - id: ana
    height: 1.72
    pose: [8.5, 10.5, 3.14159]
    script:
      - {at: 2, gesture: left_hand_wave}     # lock
      - {gesture: right_hand_wave}           # navigate: unreachable -> halt and wait
      - {at: 12, gesture: right_hand_wave}   # try again: still unreachable
      - {at: 20, gesture: left_hand_come}    # follow her instead
      - {walk_to: [8.5, 16.0], speed: 0.6}
      - {stand: 15}
expect:
  - {locked: ana, at: 5}
  - {mode: locked, at: 10}
  - {mode: locked, at: 18}
  - {mode: follow, at: 25}
  - {min_gap: 0.5}
  - {no_collision: true}
