"""A ROS_DOMAIN_ID of one's own on a shared machine: tests and benchmarks each reserve one, so
that no two graphs of several checkouts (or of a test and a benchmark) join each other over
localhost discovery. No ROS: it only picks a number.

Each id is reserved with an exclusive ``flock`` on a file of :data:`LOCK_DIR`, held for as long
as the returned handle stays open (the process' life at the most). Fast DDS accepts 0..232
(UDP port arithmetic); 0, the default graph, is kept clear, and ids go up to 200.
"""

from __future__ import annotations

import fcntl
import os
import random
import time
from pathlib import Path

__all__ = ["LOCK_DIR", "QUARANTINE_S", "release_domain_id", "reserve_domain_id"]

#: Where the per-id lock files live (shared by every checkout on the machine).
#: Not under ``$TMPDIR``: a test runs each benchmark with a TMPDIR of its own, and its graph
#: must still see the ids the tests hold.
LOCK_DIR = Path(os.environ.get("NAO_ROS_DOMAIN_LOCK_DIR", "/tmp/nao_imitation_ros_domains"))


#: A released id rests this long before it is handed out again [s].
QUARANTINE_S = 30.0


def reserve_domain_id(lock_dir: Path = LOCK_DIR, quarantine_s: float = QUARANTINE_S):
    """``(domain_id, handle)``: an id no other holder on this machine has, and the open file
    whose lock holds it (give it back with :func:`release_domain_id`).

    An id released less than ``quarantine_s`` ago is taken only when no other is free: a
    participant killed without its clean-up stays on the graph until its lease runs out (Fast
    DDS: 20 s), and a graph started on its id would find its publishers (of other types, after
    a hostile test's flood) among its own. Two CI runs side by side drew ids again within
    seconds of each other."""
    lock_dir.mkdir(parents=True, exist_ok=True)
    candidates = list(range(1, 201))
    random.SystemRandom().shuffle(candidates)
    now = time.time()

    def rested(domain_id: int) -> bool:
        try:
            return now - (lock_dir / f"{domain_id}.lock").stat().st_mtime >= quarantine_s
        except FileNotFoundError:
            return True

    candidates.sort(key=lambda i: not rested(i))  # stable: still shuffled within each part
    for domain_id in candidates:
        try:  # "a": the file's mtime stays the release's
            handle = open(lock_dir / f"{domain_id}.lock", "a")
        except PermissionError:  # another user's lock file: theirs
            continue
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        return domain_id, handle
    raise RuntimeError(f"no free ROS_DOMAIN_ID in 1..200 (locks in {lock_dir})")


def release_domain_id(handle) -> None:
    """Give the id back, marking when (its file's mtime), for the quarantine."""
    try:
        os.utime(handle.name)
    finally:
        handle.close()
