"""Running a ``tt-bringup`` (or any command that starts processes of its own) as a child.

tt-bringup starts each node in a session of its own and stops them on SIGINT or SIGTERM. Killed
outright (``subprocess.run`` kills its child on a timeout or a Ctrl-C), it cannot, and its nodes
run on. These helpers start the child in its own process group and stop it with SIGTERM first.
"""

from __future__ import annotations

import os
import signal
import subprocess
from typing import Mapping, Sequence


def stop_group(proc: subprocess.Popen, grace: float = 30.0) -> None:
    """SIGTERM to ``proc``'s process group (tt-bringup stops its nodes on it), SIGKILL after ``grace`` s."""
    for sig, wait in ((signal.SIGTERM, grace), (signal.SIGKILL, 10.0)):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(timeout=wait)
            return
        except subprocess.TimeoutExpired:
            continue


def run_stopping_cleanly(cmd: Sequence[str], timeout: float | None = None, env: Mapping[str, str] | None = None,
                         grace: float = 30.0) -> subprocess.CompletedProcess:
    """``subprocess.run(cmd, capture_output=True, text=True, timeout=...)``, except that on the timeout
    or an exception in the caller (Ctrl-C) the child is stopped by :func:`stop_group`, not killed.
    Either is raised once the child has stopped (``TimeoutExpired`` with what it printed)."""
    proc = subprocess.Popen(list(cmd), stdout=subprocess.PIPE, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL,
                            text=True, env=None if env is None else dict(env), start_new_session=True)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        stop_group(proc, grace)
        out, err = proc.communicate()
        raise subprocess.TimeoutExpired(list(cmd), timeout, output=out, stderr=err) from None
    except BaseException:
        stop_group(proc, min(grace, 10.0))
        raise
    return subprocess.CompletedProcess(list(cmd), proc.returncode, out, err)
