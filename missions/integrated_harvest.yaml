# Seed 002 scenario 3 with seed 000's activity-aware following: the worker locks the robot,
# has it follow while harvesting in all three postures (far), turns to load crates (near),
# sends the loaded robot to the drop-off site by GPS, walks there too and calls it back.
name: integrated_harvest
description: follow through harvest -> transition -> load cycles, navigate to drop-off, return
seed: 7
duration: 190
world:
  origin: {lat: 39.3621, lon: 22.9420}
  size: [45, 12]
  rows:                                  # the furrow between them runs along y = 3.5
    - {from: [5, 2], to: [45, 2], width: 0.8, height: 1.4}
    - {from: [5, 5], to: [45, 5], width: 0.8, height: 1.4}
  sites:
    drop_off: {lat: 39.3621315, lon: 22.9420232}   # (2.0, 3.5) m, in the headland
robot:
  pose: [6.0, 3.5, 0.0]
  # Pitched 26 deg down so both hips stay in the image at the loading distance (seed 000
  # §III-B), through a wide-angle lens (fx = fy = 420 px: 75 x 60 deg, a D455-class RGB-D
  # camera) so a hand waved above the head is still in the image at the 3 m lock distance
  # (the default 69 x 42 deg lens cannot show both; the neural gesture recogniser needs it).
  camera: {pitch_deg: 26, fx: 420, fy: 420}
workers:
  - id: ana
    height: 1.62
    pose: [9.0, 3.5, 3.14159]
    script:
      - {at: 2, gesture: left_hand_wave}       # lock
      - {gesture: left_hand_come}              # follow
      - {turn: 0}
      - {walk_to: [11, 3.5], speed: 0.6}
      - {harvest: semi_squat, side: left, for: 15, drift: 0.05}
      - {transition: {duration: 0.8}}
      - {load: {for: 6}}
      - {harvest: crouch, side: right, for: 15, drift: 0.05}
      - {transition: {duration: 0.7}}
      - {load: {for: 6}}
      - {harvest: standing, side: left, for: 15, drift: 0.05}
      - {transition: {duration: 0.8}}
      - {load: {for: 6}}
      - {turn: 0}
      - {walk_to: [17, 3.5], speed: 0.6}
      - {turn: robot}
      - {gesture: right_hand_wave}             # the robot takes the crates to drop_off
      - {stand: 12}                            # (simulated workers walk blindly: she lets the robot
      - {walk_to: [5.0, 3.5], speed: 0.8}      #  get ahead before walking the same way at 0.8 m/s)
      - {walk_to: [3.5, 7.0], speed: 0.8}
      - {turn: robot}
      - {gesture: right_fist}                  # back to where navigation began
      - {stand: 30}
recognisers: {gesture: neural, activity: neural}
expect:
  - {locked: ana, at: 5}
  - {mode: follow, at: 10}
  - {follow_distance_rms: 0.15, settle: 3.0}
  - {reached: drop_off, within: 130}
  - {reached: nav_start, within: 185}
  - {min_gap: 0.3}
  - {no_collision: true}
  - {ignored_commands_from_others: true}
