"""Where the package's shipped files (``config/``, ``urdf/``, ``launch/``) and node executables are.

Two layouts are supported:

* a source checkout (an editable ``pip install -e .`` or running from the tree): the files are
  read where they are in the checkout, so an edit takes effect without reinstalling, as with
  ``colcon build --symlink-install``;
* an installed package (``colcon build``, ``setup.py install``, ``pip install``): the files are
  looked up through the ament index (``share/tractor_trailer_nmpc`` under a prefix of
  ``AMENT_PREFIX_PATH``), then under ``sys.prefix``.

Executables are found as ``ros2 run`` finds them: ``lib/tractor_trailer_nmpc/<name>`` under an
ament prefix, then beside the running interpreter (a venv's ``bin``), then on ``PATH``.
"""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

PACKAGE = "tractor_trailer_nmpc"
_SOURCE_ROOT = Path(__file__).resolve().parent.parent


def source_root() -> Path | None:
    """The checkout this module was imported from, or None for an installed package."""
    return _SOURCE_ROOT if (_SOURCE_ROOT / "package.xml").is_file() and (_SOURCE_ROOT / "config").is_dir() else None


def ament_prefixes() -> list[Path]:
    """The prefixes of ``AMENT_PREFIX_PATH``, in order."""
    return [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]


def installed_share(package: str) -> Path:
    """The share directory of an installed package: through the ament index (``AMENT_PREFIX_PATH``),
    else under ``sys.prefix`` (a venv, where the ROS wheels and this package's data files install)."""
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
        try:
            return Path(get_package_share_directory(package))
        # OSError: AMENT_PREFIX_PATH is not set
        except (PackageNotFoundError, LookupError, ValueError, OSError):
            pass
    except ImportError:
        pass
    return Path(sys.prefix, "share", package)


def share_directory() -> Path:
    """The package's share directory (or the checkout's root, which has the same layout)."""
    root = source_root()
    return root if root is not None else installed_share(PACKAGE)


def interface_share(package: str) -> Path | None:
    """The share directory of an installed ROS package (its ``msg/`` definitions), or None."""
    share = installed_share(package)
    return share if (share / "package.xml").is_file() else None


def package_share(*parts: str) -> Path:
    """Path of a file shipped with the package, e.g. ``package_share("config", "vehicle.yaml")``."""
    return share_directory().joinpath(*parts)


def find_executable(name: str) -> str | None:
    """Full path of a node executable or console script, or None when none is found."""
    for prefix in ament_prefixes():
        candidate = prefix / "lib" / PACKAGE / name
        if candidate.is_file() and os.access(candidate, os.X_OK):
            return str(candidate)
    here = Path(sys.executable).parent / name
    if here.is_file():
        return str(here)
    return shutil.which(name)
