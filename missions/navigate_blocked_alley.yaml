# Seed 002: an unreachable goal "halts and waits for the locked person" -- here because a
# co-worker harvests in the only (dead-end) alley to the site. The robot gives way, finds no
# way round, and after navigation.blocked_timeout without progress halts (the event log says
# why) and waits, locked, turning in place to face her (she stands ~36 deg to its side) so
# the camera sees her arms. Once he has moved on, the locked worker sends it again.
name: navigate_blocked_alley
description: the path is blocked by a worker longer than the timeout -> halt, wait, resume on command
seed: 61
duration: 90
world:
  origin: {lat: 39.3621, lon: 22.9420}
  size: [36, 20]
  rows:
    - {from: [6, 4], to: [34, 4], width: 0.8, height: 1.8}
    - {from: [6, 8], to: [34, 8], width: 0.8, height: 1.8}
    - {from: [6, 12], to: [34, 12], width: 0.8, height: 1.8}
    - {from: [6, 16], to: [34, 16], width: 0.8, height: 1.8}
  obstacles:
    - {center: [33.5, 10.0], size: [1.0, 3.6], height: 1.5}   # a trailer closes the alley's east end
  sites:
    bay: {lat: 39.3621901, lon: 22.9422321}    # (20.0, 10.0) m, in the dead-end alley
robot:
  pose: [2.5, 10.0, 0.9]                   # facing ana
navigation: {site: bay, blocked_timeout: 15}
workers:
  - id: ana
    height: 1.68
    pose: [4.0, 12.3, 4.0]                   # in the headland, beside the alley entrance
    script:
      - {at: 2, gesture: left_hand_wave}       # lock
      - {gesture: right_hand_wave}             # navigate to bay
      - {at: 42, gesture: right_hand_wave}     # the alley is clear again: go
      - {stand: 40}
  - id: ben
    height: 1.76
    pose: [12.0, 10.0, 0.0]
    script:
      - {harvest: standing, side: left, for: 30}   # in the middle of the alley
      - {walk_to: [27.0, 10.0], speed: 1.0}        # moves on, deeper into the alley
      - {turn: 180}
      - {stand: 60}
expect:
  - {locked: ana, at: 5}
  - {mode: navigate, at: 15}
  - {mode: locked, at: 35}
  - {mode: navigate, at: 50}
  - {reached: bay, within: 85}
  - {min_gap: 0.5}
  - {no_collision: true}
