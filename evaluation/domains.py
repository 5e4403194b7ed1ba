"""ROS domain ids of one machine shared out by lock files, so stacks started side by side (a batch's
full-stack cases, two users' ``tt-bringup``) never discover each other.

``reserve_domain()`` takes the first free id of a range and holds an exclusive ``flock`` on
``<tmp>/tractor_trailer_nmpc_domain_<id>.lock`` while the returned handle is open; the kernel lets go
of it when the process ends, however it ends. The test suite's own ids (215-232) lie outside the
default range.
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from pathlib import Path
from typing import IO, Iterable

DOMAINS = range(1, 200)
"""tt-bringup's ids (ROS_DOMAIN_ID 0 is left to the user's own ROS tools)."""


def try_lock(name: str) -> IO | None:
    """The open file ``<tmp>/tractor_trailer_nmpc_<name>.lock`` under an exclusive flock, or None when
    another process holds it. The lock lasts while the file stays open (or the process lives)."""
    f = open(Path(tempfile.gettempdir()) / f"tractor_trailer_nmpc_{name}.lock", "w")
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        f.close()
        return None
    return f


def reserve_domain(ids: Iterable[int] = DOMAINS) -> tuple[int, IO]:
    """A free domain id and the open lock file that keeps it ours; RuntimeError when all are taken."""
    ids = list(ids)
    start = os.getpid() % len(ids)            # spread concurrent starts over the range
    for i in ids[start:] + ids[:start]:
        f = try_lock(f"domain_{i}")
        if f is not None:
            return i, f
    raise RuntimeError(f"no free ROS domain id in {ids[0]}-{ids[-1]}: {len(ids)} stacks are running")
