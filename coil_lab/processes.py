"""Whether a process still runs: the one check behind every lock and claim file (a run folder's lock, an editor's
claim on a track file), so a crashed holder never locks anything for good."""

from __future__ import annotations

import os


def pid_alive(pid) -> bool:
    """True when a process with id ``pid`` exists (also one this user may not signal).

    Not a process id: 0 and negative numbers (which ``os.kill`` would take as a process group), a number too
    large for the system, or anything that is not an integer, are False."""
    if isinstance(pid, bool) or not isinstance(pid, int) or pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # a process we may not signal still exists
    except (OverflowError, ValueError):
        return False
    except OSError:
        return True  # cannot tell: a lock is kept rather than broken
    return True
