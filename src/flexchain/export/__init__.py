"""Exporters: the same chain as MuJoCo MJCF (or ``MjSpec``), as SDFormat, and in a Drake
``MultibodyPlant`` (:func:`add_to_plant`), springs included.

Each exporter reads a :class:`~flexchain.chain.tree.Tree` (bodies, joints, axes, k_i, d_i,
q_ref, inertias), built from a :class:`~flexchain.description.link.FlexibleLink`, a
:class:`~flexchain.chain.chain.Chain`, a loaded :class:`~flexchain.flexmodel.FlexModel` or a
flexchain URDF, so anything flexchain can write as URDF it can write in these formats too.
"""

import warnings
from typing import Any

from flexchain.chain.point_mass import PointMass, gazebo_chain, gazebo_tree
from flexchain.chain.tree import Tree
from flexchain.errors import ExportError
from flexchain.export.drake import add_to_plant
from flexchain.export.mjcf import INTEGRATORS as MJCF_INTEGRATORS
from flexchain.export.mjcf import (
    MJCF_MAX_DEPTH,
    StepReport,
    mjcf_model,
    mjcf_spec,
    mjcf_step_report,
    to_mjcf,
    write_mjcf,
)
from flexchain.export.sdf import to_sdf, write_sdf
from flexchain.export.source import as_tree

__all__ = ["to_mjcf", "write_mjcf", "mjcf_spec", "mjcf_model", "mjcf_step_report", "StepReport",
           "MJCF_MAX_DEPTH",
           "MJCF_INTEGRATORS", "to_sdf", "write_sdf", "gazebo_chain", "gazebo_tree", "PointMass",
           "ExportError", "Tree", "as_tree", "add_to_plant"]


def __getattr__(name: str) -> Any:
    """``INTEGRATORS``, the old name of :data:`MJCF_INTEGRATORS`, with a DeprecationWarning."""
    if name == "INTEGRATORS":
        warnings.warn("flexchain.export.INTEGRATORS is deprecated and will be removed in the next "
                      "release; use flexchain.export.MJCF_INTEGRATORS (MuJoCo's integrators; "
                      "simulate's are flexchain.analysis.simulate.INTEGRATORS)",
                      DeprecationWarning, stacklevel=2)
        return MJCF_INTEGRATORS
    raise AttributeError(f"module 'flexchain.export' has no attribute {name!r}")
