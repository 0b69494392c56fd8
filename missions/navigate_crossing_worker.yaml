# GPS navigation while a second worker walks across the path: the robot slows near her,
# gives way while she is on the path, and carries on to the site once she has passed.
name: navigate_crossing_worker
description: navigate by GPS while another worker crosses the path
seed: 51
duration: 70
world:
  origin: {lat: 39.3621, lon: 22.9420}
  size: [36, 20]
  rows:
    - {from: [4, 3], to: [34, 3], width: 0.8, height: 1.8}
    - {from: [4, 17], to: [34, 17], width: 0.8, height: 1.8}
  sites:
    gate: {lat: 39.3621901, lon: 22.9423481}   # (30.0, 10.0) m
robot:
  # A wide-angle lens (fx = fy = 420 px: 75 x 60 deg, a D455-class RGB-D camera): with the
  # default 69 x 42 deg lens pitched 20 deg down, ana's waving hand leaves the top of the
  # image at 3.7 m and the neural recogniser reads the wave as a raised hand.
  camera: {fx: 420, fy: 420}
  pose: [3.0, 10.0, 0.0]
navigation: {site: gate}
workers:
  - id: ana
    height: 1.70
    pose: [6.5, 11.5, 3.14159]
    script:
      - {at: 2, gesture: left_hand_wave}     # lock
      - {gesture: right_hand_wave}           # navigate to gate
      - {walk_to: [6.5, 15.0], speed: 0.8}   # out of the way
      - {stand: 60}
  - id: ben
    height: 1.80
    pose: [15.0, 4.5, 1.5708]
    script:
      - {at: 12, walk_to: [15.0, 15.5], speed: 1.0}   # crosses the robot's path
      - {stand: 60}
expect:
  - {locked: ana, at: 5}
  - {mode: navigate, at: 10}
  - {reached: gate, within: 60}
  - {min_gap: 0.5}
  - {no_collision: true}
  - {ignored_commands_from_others: true}
