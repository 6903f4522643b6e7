"""A URDF's visual geometry for the view, with its meshes found or left out.

Mesh paths come as ``package://package/path``, ``file://`` URLs, absolute paths or paths
relative to a package folder (Pinocchio's ``package_dirs`` convention: each folder holds
packages). A mesh found in none of the folders is dropped from the view with a
:class:`~flexchain.errors.MissingMeshWarning` naming it, so that the rest of the robot and the
flexible link are still drawn. example-robot-data's folder is searched when that package is
installed and the URDF names it.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Sequence
from pathlib import Path
from urllib.parse import unquote, urlparse

import numpy as np
import pinocchio as pin
from lxml import etree

from flexchain.errors import MissingMeshWarning, RobotDataNotFoundError
from flexchain.io.robot_data import package_dir
from flexchain.io.urdf_read import parse_xml

__all__ = ["visual_geometry", "find_mesh", "search_dirs", "mesh_corners"]

_DATA_PACKAGE = "package://example-robot-data/"


def search_dirs(text: str, package_dirs: Sequence[str | os.PathLike[str]] | None) -> list[str]:
    """The folders to look meshes up in: ``package_dirs``, then example-robot-data's folder
    when the URDF text names that package and it is installed."""
    dirs = [str(d) for d in package_dirs or ()]
    if _DATA_PACKAGE in text:
        try:
            dirs.append(str(package_dir()))
        except RobotDataNotFoundError:
            pass
    return dirs


def find_mesh(filename: str, dirs: Sequence[str]) -> Path | None:
    """The file a URDF mesh ``filename`` names, or None when it is in none of ``dirs``."""
    if filename.startswith("package://"):
        rest = filename[len("package://"):]
        candidates = [Path(d) / rest for d in dirs]
    elif filename.startswith("file://"):
        candidates = [Path(unquote(urlparse(filename).path))]
    elif "://" in filename:
        return None                                      # http(s), model://: not read here
    elif os.path.isabs(filename):
        candidates = [Path(filename)]
    else:
        candidates = [Path(d) / filename for d in dirs]
    return next((c for c in candidates if c.is_file()), None)


def visual_geometry(model: pin.Model, text: str,
                    package_dirs: Sequence[str | os.PathLike[str]] | None) -> pin.GeometryModel:
    """Pinocchio's visual geometry of a URDF, its missing meshes left out (with a warning).

    Parameters
    ----------
    model : pinocchio.Model
        The kinematic model built from ``text``.
    text : str
        The URDF.
    package_dirs : sequence of path, optional
        Folders holding the packages that ``package://`` meshes name.

    Returns
    -------
    pinocchio.GeometryModel
    """
    dirs = search_dirs(text, package_dirs)
    root = parse_xml(text)
    missing = []
    for visual in root.iter("visual"):
        mesh = visual.find("geometry/mesh")
        if mesh is None:
            continue
        name = str(mesh.get("filename", ""))
        if find_mesh(name, dirs) is None:
            missing.append(name)
            parent = visual.getparent()
            assert parent is not None
            parent.remove(visual)
    if missing:
        shown = ", ".join(repr(m) for m in missing[:4])
        more = f" and {len(missing) - 4} more" if len(missing) > 4 else ""
        warnings.warn(f"{len(missing)} mesh file(s) not found, left out of the view: {shown}"
                      f"{more}; searched {dirs or 'no folder'} (give package_dirs=, the folders "
                      "holding the robot's packages)", MissingMeshWarning, stacklevel=3)
        text = etree.tostring(root, encoding="unicode")
    return pin.buildGeomFromUrdfString(model, text, pin.GeometryType.VISUAL, package_dirs=dirs)


def mesh_corners(model: pin.Model, geometry: pin.GeometryModel, q: np.ndarray) -> np.ndarray:
    """World corners (m) of the bounding boxes of the mesh files ``geometry`` draws at ``q``
    (rad), 8 per mesh, as an (n, 3) array; primitives (the flexible link's pieces) are left out:
    the centreline already frames them."""
    from pinocchio.visualize.meshcat_visualizer import hasMeshFileInfo

    data, gdata = model.createData(), pin.GeometryData(geometry)
    pin.updateGeometryPlacements(model, data, geometry, gdata, q)
    corners = []
    signs = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], dtype=float)
    for geom, placement in zip(geometry.geometryObjects, gdata.oMg, strict=True):
        if not hasMeshFileInfo(geom) or geom.geometry is None:
            continue
        geom.geometry.computeLocalAABB()
        box = geom.geometry.aabb_local
        lo, hi = np.asarray(box.min_), np.asarray(box.max_)
        local = lo + signs * (hi - lo)
        corners.append(local @ placement.rotation.T + placement.translation)
    return np.vstack(corners) if corners else np.zeros((0, 3))
