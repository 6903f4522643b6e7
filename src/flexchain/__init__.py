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

from . import analytic, memory, paper, plots, robot, view
from ._version import __version__
from .arm import Arm, DrivenJoint, RigidLink, discretize_arm
from .beam import DEFAULT_POISSON_RATIO, Beam
from .deformation import LinkDeformation, link_deformation
from .chain import Body, Chain, Joint, Visual, discretize, first_bending_frequency, planar_matrices
from .dynamics import EquationsOfMotion
from .errors import (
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
from .link import BENDINGS, LAYOUTS, PLANES, FlexibleLink, Hub
from .nonuniform import SteppedBeam, TaperedBeam
from .memory import check_fits, data_bytes
from .mimic import MimicJointWarning, MimicRelation, mimic_joints, mimic_relations
from .model import STANDARD_GRAVITY, FlexModel, build, load
from . import export
from .export import (ExportError, PointMass, gazebo_chain, mjcf_model, mjcf_spec, to_mjcf, to_sdf,
                     write_mjcf, write_sdf)
from .section import Circular, Rectangular, Tube
from .linearize import LinearModel
from .load_frame import static_summary
from .robot import MountResult, attach, link_span, splice
from .robot_data import robot_data_package_dir, robot_data_path
from .modes import Modes, UnstableConfigurationError
from .energy_guard import ENERGY_TOL
from .simulate import DEFAULT_RHO_INF, INTEGRATORS
from .statics import StaticResult
from .trajectory import Trajectory
from .urdf_read import UrdfInfo, read_urdf
from .urdf_write import urdf_string, write_urdf
from .view import Viewer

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
