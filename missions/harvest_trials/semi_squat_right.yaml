# Seed 000 §IV-C robot-following trials: semi_squat harvesting with the crop on the
# worker's right, ten harvest -> transition -> load cycles (one trial each). Run the set with
# `agribot eval following` to print Table IV.
name: trials_semi_squat_right
description: ten semi_squat harvesting trials, crop on the right
seed: 32
duration: 250
world:
  size: [50, 10]
  rows:
    - {from: [2, 2], to: [50, 2], width: 0.8, height: 1.4}
    - {from: [2, 5], to: [50, 5], width: 0.8, height: 1.4}
robot:
  pose: [3.0, 3.5, 0.0]
  # Pitched 26 deg down so both hips stay in the image at the loading distance (seed 000
  # §III-B), through a wide-angle lens (fx = fy = 420 px: 75 x 60 deg, a D455-class RGB-D
  # camera) so a hand waved above the head is still in the image at the 3 m lock distance
  # (the default 69 x 42 deg lens cannot show both; the neural gesture recogniser needs it).
  camera: {pitch_deg: 26, fx: 420, fy: 420}
workers:
  - id: worker
    height: 1.68
    pose: [6.0, 3.5, 3.14159]
    script:
      - {at: 1, gesture: left_hand_wave}
      - {gesture: left_hand_come}
      - {turn: 0}
      - {harvest: semi_squat, side: right, for: 12, drift: 0.05}
      - {transition: {duration: 0.6}}
      - {load: {for: 5}}
      - {harvest: semi_squat, side: right, for: 14, drift: 0.05}
      - {transition: {duration: 0.7}}
      - {load: {for: 5}}
      - {harvest: semi_squat, side: right, for: 16, drift: 0.05}
      - {transition: {duration: 0.8}}
      - {load: {for: 5}}
      - {harvest: semi_squat, side: right, for: 12, drift: 0.05}
      - {transition: {duration: 0.9}}
      - {load: {for: 5}}
      - {harvest: semi_squat, side: right, for: 14, drift: 0.05}
      - {transition: {duration: 0.6}}
      - {load: {for: 5}}
      - {harvest: semi_squat, side: right, for: 16, drift: 0.05}
      - {transition: {duration: 0.7}}
      - {load: {for: 5}}
      - {harvest: semi_squat, side: right, for: 12, drift: 0.05}
      - {transition: {duration: 0.8}}
      - {load: {for: 5}}
      - {harvest: semi_squat, side: right, for: 14, drift: 0.05}
      - {transition: {duration: 0.9}}
      - {load: {for: 5}}
      - {harvest: semi_squat, side: right, for: 16, drift: 0.05}
      - {transition: {duration: 0.6}}
      - {load: {for: 5}}
      - {harvest: semi_squat, side: right, for: 12, drift: 0.05}
      - {transition: {duration: 0.7}}
      - {load: {for: 5}}
      - {stand: 20}
recognisers: {gesture: neural, activity: neural}
expect:
  - {mode: follow, at: 8}
  - {min_gap: 0.3}
  - {no_collision: true}
