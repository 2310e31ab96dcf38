"""Keep DDS on this machine and give each run a ROS domain of its own.

Every ROS process the project starts (tests, demo, benchmarks, bringup) runs
with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a ``ROS_DOMAIN_ID``
that no concurrent run holds. Both stay overridable: a value already in the
environment is kept (a real robot sets its own).

Domains are leased with an exclusive ``flock`` on a file per domain in the
temporary directory, so concurrent runs on one machine never share one; the
lease ends when the holder closes the file or dies.

Every such process also gets the project's Fast DDS profile
(``config/fastdds.xml``: user data over UDPv4, no shared-memory ports, whose
health check stalled a survivor for 1 s after a peer's SIGKILL; see
docs/faults.md), unless the environment already names a
profile file of its own.
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from collections.abc import Mapping, MutableMapping
from pathlib import Path
from typing import IO

LOCALHOST = "LOCALHOST"
DDS_PROFILE_FILE = "fastdds.xml"
"""The project's Fast DDS XML profile, in eh_msgs_py's config directory."""
DDS_PROFILE_VARIABLES = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")
"""The variables Fast DDS reads its default profile file from (2.x, 3.x)."""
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


def dds_profile_path() -> Path:
    """Path of the project's Fast DDS profile (installed share, or the source checkout)."""
    from eh_msgs_py.config import config_file  # noqa: PLC0415 - keeps this module import-light

    return config_file("eh_msgs_py", DDS_PROFILE_FILE)


def dds_profile_env(env: MutableMapping[str, str]) -> MutableMapping[str, str]:
    """Point Fast DDS at the project's profile in ``env`` (in place; also returned).

    A profile file already named by either variable is the user's choice and
    wins: then both variables are left as they are.
    """
    if any(env.get(name) for name in DDS_PROFILE_VARIABLES):
        return env
    path = str(dds_profile_path())
    for name in DDS_PROFILE_VARIABLES:
        env[name] = path
    return env


def local_ros_env(
    domain_id: int, base: Mapping[str, str] | None = None, *, force: bool = False
) -> dict[str, str]:
    """An environment for a child ROS process kept on loopback in ``domain_id``, with the DDS profile.

    Values already in ``base`` (default: ``os.environ``) win unless ``force``;
    a DDS profile file named in ``base`` always wins (:func:`dds_profile_env`).
    """
    env = dict(os.environ if base is None else base)
    dds_profile_env(env)
    if force or not env.get("ROS_AUTOMATIC_DISCOVERY_RANGE"):
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = LOCALHOST
    if force or not env.get("ROS_DOMAIN_ID"):
        env["ROS_DOMAIN_ID"] = str(domain_id)
    return env
