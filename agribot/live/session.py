"""Opening the Zenoh session agribot runs in: peer or client, explicit endpoints, an optional config file.

``--connect tcp/HOST:7447`` reaches the robot's zenoh-bridge-ros2dds (or a Zenoh router that
rmw_zenoh nodes use); ``--listen tcp/0.0.0.0:7447`` lets the robot's bridge connect to us.
Multicast scouting (UDP 224.0.0.224:7446) finds peers on the LAN by itself; it is off when
endpoints are given explicitly, so a test or a robot talks to exactly whom it names.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal


@dataclass(frozen=True)
class SessionOptions:
    """How to open the session: ``mode`` peer or client; ``connect``/``listen`` endpoint lists
    (``tcp/127.0.0.1:7447``); ``config_file`` a Zenoh JSON5 config applied first (the other options
    override it); ``multicast`` scouting on/off (None: on only when no endpoint is given)."""

    mode: Literal["peer", "client"] = "peer"
    connect: tuple[str, ...] = ()
    listen: tuple[str, ...] = ()
    config_file: str | Path | None = None
    multicast: bool | None = None
    extra: dict[str, Any] = field(default_factory=dict)  # more "path": value settings (JSON values)

    def settings(self) -> dict[str, Any]:
        """The ``key/path -> value`` settings this inserts into the Zenoh config."""
        multicast = self.multicast if self.multicast is not None else not (self.connect or self.listen)
        out: dict[str, Any] = {"mode": self.mode, "scouting/multicast/enabled": multicast}
        if self.connect:
            out["connect/endpoints"] = list(self.connect)
        if self.listen:
            out["listen/endpoints"] = list(self.listen)
        if not multicast:
            out["scouting/gossip/enabled"] = False
        return out | self.extra


def open_session(options: SessionOptions) -> Any:
    """A ``zenoh.Session`` opened with ``options`` (needs the ``live`` extra: eclipse-zenoh)."""
    try:
        import zenoh
    except ImportError as exc:
        raise ImportError('the live runner needs eclipse-zenoh: pip install "agribot[live]"') from exc
    conf = zenoh.Config.from_file(str(options.config_file)) if options.config_file else zenoh.Config()
    for key, value in options.settings().items():
        conf.insert_json5(key, json.dumps(value))
    return zenoh.open(conf)
