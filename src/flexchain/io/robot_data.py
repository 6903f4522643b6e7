"""Where PyPI's example-robot-data keeps its robots (a cmeel package with no importable module).

Its files are under ``<prefix>/share/example-robot-data/robots/``, with meshes named
``package://example-robot-data/robots/...``; its install record (``importlib.metadata``) says
where, whatever the prefix. :mod:`flexchain.robots.data` names the robots; this finds the folder,
for the layers that resolve mesh paths too.
"""

from __future__ import annotations

import importlib.metadata
from pathlib import Path

from flexchain.errors import RobotDataNotFoundError

__all__ = ["DISTRIBUTION", "robots_dir", "package_dir"]

#: The distribution's name (``pip install example-robot-data``).
DISTRIBUTION = "example-robot-data"
_MARK = "example-robot-data/robots/"


def robots_dir() -> Path:
    """The package's ``robots/`` folder.

    Raises
    ------
    RobotDataNotFoundError
        The package is not installed, or holds no URDF.
    """
    try:
        dist = importlib.metadata.distribution(DISTRIBUTION)
    except importlib.metadata.PackageNotFoundError:
        raise RobotDataNotFoundError(f"the package {DISTRIBUTION} is not installed (pip install "
                                     f"{DISTRIBUTION}); it holds the robots' URDFs") from None
    for f in dist.files or ():
        text = str(f).replace("\\", "/")
        if _MARK in text and text.endswith(".urdf"):
            path = Path(str(dist.locate_file(f)))
            root = Path(str(path)[: str(path).replace("\\", "/").rindex(_MARK) + len(_MARK)])
            if root.is_dir():
                return root
    raise RobotDataNotFoundError(f"{DISTRIBUTION} is installed but holds no robots/ folder of "
                                 "URDFs")


def package_dir() -> Path:
    """The folder holding the ``example-robot-data`` package folder (Pinocchio's
    ``package_dirs`` convention for ``package://example-robot-data/...``).

    Raises
    ------
    RobotDataNotFoundError
        The package is not installed.
    """
    return robots_dir().parents[1]
