"""The emergency-stop latch of a live robot, kept on disk so a restarted stack is still stopped.

The tree latches the e-stop in memory; a stack killed and started again mid-run would forget it.
:class:`EStopLatch` writes a small file when the stack enters the emergency stop and removes it
only on the operator's explicit reset message, so a restart without that reset keeps the robot
at zero velocity. The file is written atomically (temporary name in the same folder, then rename).
"""

from __future__ import annotations

import json
import os
import tempfile
import time
from pathlib import Path


class EStopLatch:
    """``latched`` while ``path`` exists; :meth:`engage` creates it, :meth:`clear` (the reset) removes it."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)

    @property
    def latched(self) -> bool:
        return self.path.exists()

    def engage(self, why: str) -> None:
        """Latch (idempotent), recording ``why`` and the wall-clock time."""
        if self.latched:
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".estop-", dir=self.path.parent)
        with os.fdopen(fd, "w") as f:
            json.dump({"why": why, "unix_s": time.time()}, f)
        os.replace(tmp, self.path)

    def clear(self) -> bool:
        """The operator's reset: unlatch; True when it was latched."""
        try:
            self.path.unlink()
        except FileNotFoundError:
            return False
        return True
