"""What a fleet needs to file a bag: the recorder's custom data (``metadata.yaml`` and MCAP).

The recorder writes these keys into the bag's ``custom_data`` (rosbag2 ``metadata.yaml``) and into an
MCAP metadata record named :data:`eh_bag.storage.FLEET_METADATA` at the head of every part:

- ``rig_id``: the recorder's ``rig_id`` parameter (default: the host name);
- ``namespace``: the loop's namespace;
- ``start_wall``: the wall-clock (UTC, ISO 8601) start of the recording, ``start_wall_ns`` the same
  in ns since the epoch: real even in lockstep, where the bag's own times are sim time;
- ``software_version``: the eh_bag package version;
- ``plant_file`` / ``design_file``: the files in use (empty: the package defaults / the preset's
  model), ``config_hash``: sha256 (first 16 hex digits) of their contents, so that runs of one rig
  with another plant or design file are told apart.
"""

from __future__ import annotations

import hashlib
import socket
import time
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path

FLEET_KEYS = (
    "rig_id",
    "namespace",
    "start_wall",
    "start_wall_ns",
    "software_version",
    "plant_file",
    "design_file",
    "config_hash",
)


def software_version() -> str:
    """The installed eh_bag version ("unknown" outside an installation)."""
    try:
        return metadata.version("eh_bag")
    except metadata.PackageNotFoundError:
        return "unknown"


def default_plant_file() -> Path:
    """The plant file the simulator reads without ``config_file``."""
    from eh_plant_sim.core.parameters import default_config_path  # noqa: PLC0415

    return Path(default_config_path())


def config_hash(plant_file: str, design_file: str) -> str:
    """sha256 over the plant file's bytes (the package default when empty) and the design file's."""
    digest = hashlib.sha256()
    for label, name in (("plant", plant_file), ("design", design_file)):
        digest.update(label.encode() + b"\0")
        path = Path(name) if name else (default_plant_file() if label == "plant" else None)
        if path is not None:
            try:
                digest.update(path.read_bytes())
            except OSError:
                digest.update(f"unreadable:{path}".encode())
        digest.update(b"\0")
    return digest.hexdigest()[:16]


def fleet_data(
    rig_id: str, namespace: str, plant_file: str = "", design_file: str = "", now_ns: int | None = None
) -> dict[str, str]:
    """The custom data of a recording starting now (all values strings, as rosbag2 stores them)."""
    start = time.time_ns() if now_ns is None else now_ns
    return {
        "rig_id": rig_id or socket.gethostname(),
        "namespace": namespace,
        "start_wall": datetime.fromtimestamp(start / 1e9, tz=UTC).isoformat(timespec="microseconds"),
        "start_wall_ns": str(start),
        "software_version": software_version(),
        "plant_file": plant_file,
        "design_file": design_file,
        "config_hash": config_hash(plant_file, design_file),
    }
