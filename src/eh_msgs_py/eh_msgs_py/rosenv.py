"""Keep DDS on this machine and give each run a ROS domain of its own.

Every ROS process the project starts (tests, demo, benchmarks, bringup) runs
with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a ``ROS_DOMAIN_ID``
that no concurrent run holds. Both stay overridable: a value already in the
environment is kept (a real robot sets its own).

Domains are leased with an exclusive ``flock`` on a file per domain in the
temporary directory, so concurrent runs on one machine never share one; the
lease ends when the holder closes the file or dies.
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import IO

LOCALHOST = "LOCALHOST"
# Fast DDS on Linux accepts domains 0..232; 0 is the shared default, skip it
# and the low range people use by hand.
_LEASE_RANGE = range(101, 233)
_LEASE_DIR = Path(tempfile.gettempdir()) / "eh_ros_domains"


class DomainLease:
    """An exclusive lease on one ROS domain ID; release with :meth:`close`."""

    def __init__(self, domain_id: int, handle: IO[str] | None) -> None:
        self.domain_id = domain_id
        self._handle = handle

    def close(self) -> None:
        """Give the domain back."""
        if self._handle is not None:
            self._handle.close()
            self._handle = None

    def __enter__(self) -> DomainLease:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def lease_domain(preferred: int | None = None) -> DomainLease:
    """Lease a free domain ID (``preferred`` first, if given).

    Raises RuntimeError when every domain of the range is taken.
    """
    _LEASE_DIR.mkdir(parents=True, exist_ok=True)
    start = (os.getpid() % len(_LEASE_RANGE)) if preferred is None else 0
    candidates = list(_LEASE_RANGE[start:]) + list(_LEASE_RANGE[:start])
    if preferred is not None:
        candidates.insert(0, preferred)
    for domain in candidates:
        handle = open(_LEASE_DIR / f"{domain}.lock", "w", encoding="utf-8")  # noqa: SIM115
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        return DomainLease(domain, handle)
    raise RuntimeError(f"no free ROS domain in {_LEASE_RANGE.start}..{_LEASE_RANGE.stop - 1}")


def local_ros_env(
    domain_id: int, base: Mapping[str, str] | None = None, *, force: bool = False
) -> dict[str, str]:
    """An environment for a child ROS process kept on loopback in ``domain_id``.

    Values already in ``base`` (default: ``os.environ``) win unless ``force``.
    """
    env = dict(os.environ if base is None else base)
    if force or not env.get("ROS_AUTOMATIC_DISCOVERY_RANGE"):
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = LOCALHOST
    if force or not env.get("ROS_DOMAIN_ID"):
        env["ROS_DOMAIN_ID"] = str(domain_id)
    return env
