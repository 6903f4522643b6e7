"""Exporters: the same chain as MuJoCo MJCF (or ``MjSpec``) and as SDFormat, springs included.

Each exporter reads a :class:`~flexchain.export.tree.Tree` (bodies, joints, axes, k_i, d_i,
q_ref, inertias), built from a :class:`~flexchain.link.FlexibleLink`, a
:class:`~flexchain.chain.Chain`, a loaded :class:`~flexchain.model.FlexModel` or a flexchain URDF,
so anything flexchain can write as URDF it can write in these formats too.
"""

from .mjcf import INTEGRATORS, MJCF_MAX_DEPTH, mjcf_model, mjcf_spec, to_mjcf, write_mjcf
from .point_mass import PointMass, gazebo_chain, gazebo_tree
from .sdf import to_sdf, write_sdf
from .tree import ExportError, Tree, as_tree

__all__ = ["to_mjcf", "write_mjcf", "mjcf_spec", "mjcf_model", "MJCF_MAX_DEPTH", "INTEGRATORS",
           "to_sdf", "write_sdf", "gazebo_chain", "gazebo_tree", "PointMass", "ExportError",
           "Tree", "as_tree"]
