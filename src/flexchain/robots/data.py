"""Where PyPI's example-robot-data keeps its robots' URDFs (a UR5, a Panda, a Kinova Jaco2, ...).

The package has no importable Python module: it is a cmeel package that installs its files under
``<site-packages>/cmeel.prefix/share/example-robot-data/robots/``, with meshes named
``package://example-robot-data/robots/...``. Its install record (``importlib.metadata``) says
where the files are, whatever the prefix.
"""

from __future__ import annotations

from pathlib import Path

from flexchain.errors import RobotDataNotFoundError, SpecError
from flexchain.io.robot_data import DISTRIBUTION, package_dir, robots_dir

__all__ = ["ROBOT_FILES", "robot_data_path", "robot_data_package_dir"]

#: Short names of robots used in flexchain's examples, and their files under ``robots/``.
ROBOT_FILES: dict[str, str] = {
    "ur5": "ur_description/urdf/ur5_robot.urdf",
    "panda": "panda_description/urdf/panda.urdf",
    "kinova": "kinova_description/robots/kinova.urdf",
    "z1": "z1_description/urdf/z1.urdf",
    "talos_left_arm": "talos_data/robots/talos_left_arm.urdf",
    "tiago_pro": "tiago_pro_description/robots/tiago_pro.urdf",
    "so100": "so_arm_description/urdf/so100.urdf",
}
_DIST = DISTRIBUTION


def robot_data_path(name: str) -> Path:
    """The URDF of a robot of example-robot-data.

    Parameters
    ----------
    name : str
        A short name (``"ur5"``, ``"panda"``, ``"kinova"``, ``"z1"``, ...: :data:`ROBOT_FILES`)
        or a path relative to the package's ``robots/`` folder
        (``"ur_description/urdf/ur10_robot.urdf"``).

    Returns
    -------
    pathlib.Path
        The file (it exists).

    Raises
    ------
    RobotDataNotFoundError
        The package is not installed, or has no such file.
    SpecError
        ``name`` is empty or leaves the ``robots/`` folder.
    """
    if not isinstance(name, str) or not name or ".." in Path(name).parts \
            or Path(name).is_absolute():
        raise SpecError("name", name, f"one of {', '.join(ROBOT_FILES)} or a path inside "
                                      f"{_DIST}'s robots/ folder")
    path = robots_dir() / ROBOT_FILES.get(name, name)
    if not path.is_file():
        raise RobotDataNotFoundError(f"{_DIST} has no robot file {ROBOT_FILES.get(name, name)!r} "
                                     f"under {str(path.parent)!r}; short names: "
                                     f"{', '.join(ROBOT_FILES)}")
    return path


def robot_data_package_dir() -> Path:
    """The folder to give as ``package_dirs`` for its ``package://example-robot-data/...``
    meshes (Pinocchio's convention: the folder that holds the package folder).

    Raises
    ------
    RobotDataNotFoundError
        The package is not installed.
    """
    return package_dir()
