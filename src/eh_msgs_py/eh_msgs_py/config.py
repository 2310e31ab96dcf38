"""Locate a package's installed configuration files.

On a built workspace the files are in ``share/<package>/config`` (found
through the ament index); in a source checkout installed in editable mode
(the project's ``.venv``) they are in ``src/<package>/config``.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path


def config_dir(package: str) -> Path:
    """Directory of ``package``'s YAML configuration files.

    Raises FileNotFoundError naming the package when neither location exists.
    """
    try:
        from ament_index_python.packages import (  # noqa: PLC0415 - optional at import time
            PackageNotFoundError,
            get_package_share_directory,
        )

        try:
            share = Path(get_package_share_directory(package)) / "config"
            if share.is_dir():
                return share
        except (PackageNotFoundError, OSError, ValueError):
            pass
    except ImportError:
        pass
    found = importlib.util.find_spec(package)
    if found is not None and found.origin is not None:
        source = Path(found.origin).resolve().parent.parent / "config"
        if source.is_dir():
            return source
    raise FileNotFoundError(f"no config directory for package {package!r}")


def config_file(package: str, name: str) -> Path:
    """Path of ``name`` (e.g. ``tuned.yaml``) in ``package``'s config directory."""
    path = config_dir(package) / name
    if not path.is_file():
        raise FileNotFoundError(f"{package}: no config file {name!r} in {path.parent}")
    return path
