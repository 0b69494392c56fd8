"""ROS 2 topic names -> Zenoh key expressions, as ``zenoh-bridge-ros2dds`` routes them.

The bridge publishes each ROS 2 topic's CDR bytes on the key that is the topic's absolute
name without its leading ``/``; a bridge started with a namespace (``-n /bot1`` or
``ros2dds.namespace`` in its config) puts that namespace in front of every topic, absolute
ones included (``/cmd_vel`` on the robot is ``bot1/cmd_vel`` on Zenoh). This is the mapping of
the bridge's ``ros2_name_to_key_expr`` (zenoh-plugin-ros2dds, ``src/ros2_utils.rs``).

``rmw_zenoh`` keys differ (``<domain>/<name>/<dds type>/<type hash>``, with liveliness tokens
for discovery): on a robot running rmw_zenoh, run the bridge beside it or see the README.
"""

from __future__ import annotations


def bridge_key(ros_name: str, bridge_namespace: str = "/") -> str:
    """The Zenoh key of absolute ROS 2 name ``ros_name`` behind a bridge with ``bridge_namespace``.

    >>> bridge_key("/camera/color/image_raw")
    'camera/color/image_raw'
    >>> bridge_key("/cmd_vel", "/bot1")
    'bot1/cmd_vel'
    """
    if not ros_name.startswith("/") or ros_name.endswith("/") or "//" in ros_name:
        raise ValueError(f"{ros_name!r} is not an absolute ROS 2 name")
    ns = bridge_namespace.strip("/")
    return f"{ns}/{ros_name[1:]}" if ns else ros_name[1:]
