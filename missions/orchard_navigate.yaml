# Seed 002 GPS navigation in an orchard: the straight line from the robot to the site crosses
# four crop rows, so the planner goes round the row ends (headland turn) into the site's alley.
name: orchard_navigate
description: navigate by GPS to a site whose straight line crosses crop rows
seed: 21
duration: 110
world:
  origin: {lat: 39.3621, lon: 22.9420}
  size: [40, 28]
  rows:                                      # 4 m spacing, 3.2 m alleys, headlands x < 6 and x > 34
    - {from: [6, 4], to: [34, 4], width: 0.8, height: 1.8}
    - {from: [6, 8], to: [34, 8], width: 0.8, height: 1.8}
    - {from: [6, 12], to: [34, 12], width: 0.8, height: 1.8}
    - {from: [6, 16], to: [34, 16], width: 0.8, height: 1.8}
    - {from: [6, 20], to: [34, 20], width: 0.8, height: 1.8}
    - {from: [6, 24], to: [34, 24], width: 0.8, height: 1.8}
  sites:
    bin_drop: {lat: 39.3622621, lon: 22.9421624}   # (14.0, 18.0) m, in the alley between rows 16 and 20
robot:
  pose: [20.0, 1.8, 3.14159]                 # south headland, facing west
navigation: {site: bin_drop}
workers:
  - id: ana
    height: 1.66
    pose: [16.5, 1.8, 0.0]                   # in front of the robot
    script:
      - {at: 2, gesture: left_hand_wave}     # lock
      - {gesture: right_hand_wave}           # navigate to bin_drop
      - {walk_to: [16.5, 0.4], speed: 0.8}   # steps out of the way
      - {walk_to: [26.0, 0.4], speed: 0.8}   # ... and round behind the robot
      - {stand: 90}
expect:
  - {locked: ana, at: 5}
  - {mode: navigate, at: 10}
  - {reached: bin_drop, within: 100}
  - {mode: locked, at: 105}
  - {min_gap: 0.5}
  - {no_collision: true}
