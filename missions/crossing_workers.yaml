# Seed 001 / 002: identities through crossings. ana locks the robot and has it follow her
# along the furrow; ben walks across the field twice, through the crop rows (his legs hidden
# by them) and across ana's furrow just beyond her, so that for a moment both are within a
# few decimetres of each other. The robot must keep following ana only, and no track may
# change the person it stands for.
name: crossing_workers
description: a second worker crosses the locked worker's path behind crop rows, twice
seed: 11
duration: 40
world:
  size: [30, 12]
  rows:                                        # furrows along y = 3.5 and y = 6.5
    - {from: [4, 2], to: [30, 2], width: 0.8, height: 1.2}
    - {from: [4, 5], to: [30, 5], width: 0.8, height: 1.2}
    - {from: [4, 8], to: [30, 8], width: 0.8, height: 1.2}
  occlusion_zones:                             # weeds where ben crosses: knees and feet vanish
    - {center: [12.4, 3.5], size: [0.8, 1.6], height: 0.6}
    - {center: [17.3, 3.5], size: [0.8, 1.6], height: 0.6}
robot:
  pose: [2.0, 3.5, 0.0]
perception:
  following_point: hips_knees                  # seed 001: midpoint of both hips and knees
  leg_prediction: true                         # seed 001 Eq 1-2: STS-GCN legs fused with observations
workers:
  - id: ana
    height: 1.62
    pose: [5.5, 3.5, 3.14159]
    script:
      - {at: 2, gesture: left_hand_wave}       # lock
      - {gesture: left_hand_come}              # follow
      - {turn: 0}
      - {walk_to: [17, 3.5], speed: 0.5}
      - {stand: 20}
  - id: ben
    height: 1.80
    build: 1.1
    pose: [12.4, 9.5, -1.5708]
    script:
      - {at: 12.2, walk_to: [12.4, 0.5], speed: 0.8}   # first crossing, just beyond ana
      - {walk_to: [17.45, 0.5], speed: 1.0}            # along the next furrow, behind a row
      - {walk_to: [17.45, 9.5], speed: 0.9}            # second crossing, just beyond her
      - {stand: 10}
expect:
  - {locked: ana, at: 8}
  - {mode: follow, at: 12}
  - {mode: follow, at: 30}
  - {followed_only: ana}
  - {identity_switches: 0}
  - {min_gap: 0.5}
  - {no_collision: true}
