"""Shared by the benchmark scripts: the repository root and its source packages on ``sys.path``.

The benchmarks run the code of this checkout (``src/<package>``), as the tests do, so a figure
always belongs to the source next to it.
"""

import atexit
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SRC_PATHS = [str(d) for d in sorted((REPO / "src").iterdir()) if (d / "package.xml").is_file()]
PYTHONPATH = ":".join(SRC_PATHS)
sys.path[:0] = [p for p in SRC_PATHS if p not in sys.path]


def ros_domain_id() -> int:
    """The benchmark's ROS_DOMAIN_ID: ``$ROS_DOMAIN_ID`` when set (the machine's own rule for
    who uses which graph), else one no test or benchmark on this machine holds, reserved for
    the life of the process with the same per-id lock files the tests use (nao_common.ros_domains),
    so a benchmark never joins another graph."""
    import os

    from nao_common.ros_domains import reserve_domain_id

    if os.environ.get("ROS_DOMAIN_ID", "").isdigit():
        return int(os.environ["ROS_DOMAIN_ID"])
    domain_id, handle = reserve_domain_id()
    if not _HELD:
        atexit.register(_release_held)
    _HELD.append(handle)
    return domain_id


def _release_held() -> None:
    from nao_common.ros_domains import release_domain_id

    for handle in _HELD:
        release_domain_id(handle)


_HELD: list = []  # the open lock files of the reserved ids
