"""agribot on a live ROS 2 robot over Zenoh: transport, CDR messages, watchdog and the seam to the stack.

Modules, one job each: :mod:`config` (the ``live:`` YAML section), :mod:`keys` (ROS names ->
Zenoh keys of zenoh-bridge-ros2dds), :mod:`messages` (CDR through rosbags), :mod:`session`
(opening a Zenoh session), :mod:`mailbox` (latest-only slots), :mod:`latch` (the e-stop latch
that survives restarts), :mod:`watchdog` (zero velocity on every fault), :mod:`pose_worker`
(pose estimation off the control thread), :mod:`brain` (the stack behind one narrow Protocol),
:mod:`node` (wiring them into one peer), :mod:`robot_peer` (a scripted robot for tests and the
benchmark) and :mod:`cli` (``agribot live``). The benchmark is a tool beside it,
:mod:`agribot.livebench`. Importing this package does not import zenoh.
"""
