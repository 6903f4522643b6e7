"""flexchain: flexible robot links as chains of rigid segments with torsional springs.

A beam clamped to a hub is discretized into N rigid pieces joined by revolute joints with
springs k = E·I/l. flexchain writes the chain as a URDF (the springs stored in the file), loads
it into Pinocchio and adds the springs and dampers to its dynamics, and solves static
equilibria from small deflections to the elastica. SI units throughout.

>>> import flexchain as fc
>>> beam = fc.Beam.rectangular(length=0.5, width=0.08, thickness=0.001,
...                            youngs_modulus=200e9, density=7850.0)
>>> arm = fc.build(fc.FlexibleLink(beam, segments=50))
>>> eq = arm.static_equilibrium(tip_force=(0, 0, -2.0), gravity=False)
"""

from flexchain import analytic
from flexchain.chain import memory
from flexchain import paper
from flexchain.view import plots
from flexchain.robots import mount as robot
from flexchain import view
from flexchain._version import __version__
from flexchain.description.arm import Arm, DrivenJoint, RigidLink
from flexchain.chain.arm import discretize_arm
from flexchain.description.beam import DEFAULT_POISSON_RATIO, Beam
from flexchain.model.deformation import LinkDeformation, link_deformation
from flexchain.chain.chain import Body, Chain, Joint, Visual, discretize, first_bending_frequency, planar_matrices
from flexchain.model.dynamics import EquationsOfMotion
from flexchain.errors import (
    FileFormatError,
    FlexchainError,
    SimulationError,
    InputShapeError,
    SingularInertiaError,
    ModelTooLargeError,
    NameClashError,
    OutputFolderNotFoundError,
    OutputPathError,
    RobotDataNotFoundError,
    SpecError,
    StaticSolveError,
    URDFError,
    ViewerConnectionError,
)
from flexchain.description.link import BENDINGS, LAYOUTS, PLANES, FlexibleLink, Hub
from flexchain.description.nonuniform import SteppedBeam, TaperedBeam
from flexchain.chain.memory import check_fits, data_bytes
from flexchain.model.mimic import MimicJointWarning, MimicRelation, mimic_joints, mimic_relations
from flexchain.flexmodel import FlexModel, build, load
from flexchain.units import STANDARD_GRAVITY
from flexchain import export
from flexchain.export import (ExportError, PointMass, gazebo_chain, mjcf_model, mjcf_spec, to_mjcf, to_sdf,
                     write_mjcf, write_sdf)
from flexchain.description.section import Circular, Rectangular, Tube
from flexchain.analysis.linearize import LinearModel
from flexchain.analysis.load_frame import static_summary
from flexchain.robots.mount import MountResult, attach, link_span, splice
from flexchain.robots.data import robot_data_package_dir, robot_data_path
from flexchain.analysis.modes import Modes, UnstableConfigurationError
from flexchain.analysis.energy_guard import ENERGY_TOL
from flexchain.analysis.simulate import DEFAULT_RHO_INF, INTEGRATORS
from flexchain.analysis.statics import StaticResult
from flexchain.analysis.trajectory import Trajectory
from flexchain.io.urdf_read import UrdfInfo, read_urdf
from flexchain.io.urdf_write import urdf_string, write_urdf
from flexchain.view.viewer import Viewer

__all__ = [
    "__version__",
    "analytic",
    "paper",
    "plots",
    "view",
    "robot",
    "Viewer",
    "attach",
    "splice",
    "link_span",
    "MountResult",
    "robot_data_path",
    "robot_data_package_dir",
    "RobotDataNotFoundError",
    "static_summary",
    "Beam",
    "DEFAULT_POISSON_RATIO",
    "Rectangular",
    "Circular",
    "Tube",
    "FlexibleLink",
    "Arm",
    "DrivenJoint",
    "RigidLink",
    "discretize_arm",
    "LinkDeformation",
    "link_deformation",
    "memory",
    "SteppedBeam",
    "TaperedBeam",
    "BENDINGS",
    "Hub",
    "LAYOUTS",
    "PLANES",
    "Body",
    "Joint",
    "Visual",
    "Chain",
    "discretize",
    "planar_matrices",
    "first_bending_frequency",
    "urdf_string",
    "write_urdf",
    "read_urdf",
    "UrdfInfo",
    "load",
    "build",
    "FlexModel",
    "StaticResult",
    "EquationsOfMotion",
    "Modes",
    "Trajectory",
    "INTEGRATORS",
    "DEFAULT_RHO_INF",
    "ENERGY_TOL",
    "LinearModel",
    "STANDARD_GRAVITY",
    "data_bytes",
    "check_fits",
    "MimicJointWarning",
    "mimic_joints",
    "mimic_relations",
    "MimicRelation",
    "FlexchainError",
    "SpecError",
    "URDFError",
    "ModelTooLargeError",
    "NameClashError",
    "InputShapeError",
    "SingularInertiaError",
    "StaticSolveError",
    "SimulationError",
    "FileFormatError",
    "OutputPathError",
    "OutputFolderNotFoundError",
    "ViewerConnectionError",
    "UnstableConfigurationError",
    "export",
    "to_mjcf",
    "write_mjcf",
    "mjcf_spec",
    "mjcf_model",
    "to_sdf",
    "write_sdf",
    "gazebo_chain",
    "PointMass",
    "ExportError",
]
