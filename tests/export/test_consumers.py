"""Every file flexchain writes, by default, is the same model in the simulators that read it.

For the examples' specs, the links of every kind (hub, uniform layout, spatial, axial) and
robots made by ``splice`` / ``attach``:

* Gazebo: SDFormat's own URDF converter (``ign sdf -p``) keeps every link and movable joint of
  the default URDF with its spring and damping, and ``ign sdf -k`` passes, for the URDF and for
  ``write_sdf``'s output;
* Drake: the URDF through :func:`flexchain.export.drake.add_to_plant`, flexchain's SDF and
  SDFormat's conversion of the URDF through Drake's plain SDFormat parser (which reads the
  springs itself); MuJoCo: the MJCF exporter's model. Each is solved with the simulator's own
  mass matrix, gravity and spring forces: its static equilibrium under gravity (a root solve of
  its forces, driven joints held at zero) and the first three natural frequencies of the straight
  shape (its M and its springs, driven joints locked), against flexchain's.

Same model, same equations: the differences are round-off, amplified by the conditioning of
the stiffness (k_max/k_min up to ~1e4 here) and of the eigenproblem; the bound 1e-6 relative
leaves four orders of magnitude above the measured <= 1e-10 (benchmarks/bench_drake.py:
2.5e-11 of the deflection, 9e-11 in the frequencies) and catches any lost mass, spring or
inertia (a hub's rotor inertia dropped changes M by 10 %).
"""

from __future__ import annotations

import math
import subprocess
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize
from lxml import etree

import flexchain as fc
import mujoco_reference
from conftest import require_module, require_tool
from flexchain.export.source import as_tree
from flexchain.io.spec import load_spec

REPO = Path(__file__).resolve().parents[2]
G = 9.80665
REL = 1e-6

_BEAM = fc.Beam.rectangular(0.5, 0.03, 0.002, 200e9, 7850.0)
_ROD = fc.Beam.circular(0.5, 0.01, 70e9, 2700.0)
_TUBE = fc.Beam.tube(0.4, 0.03, 0.026, youngs_modulus=70e9, density=2700.0)


def _spliced_ur5() -> str:
    from flexchain.robots.data import robot_data_package_dir, robot_data_path

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="splice: the flexible link's length")
        return fc.splice(robot_data_path("ur5"), "forearm_link",
                         fc.FlexibleLink(_TUBE, segments=4, damping_ratio=0.02),
                         package_dirs=[robot_data_package_dir()]).urdf


def _attached_kinova() -> str:
    from flexchain.robots.data import robot_data_package_dir, robot_data_path

    return fc.attach(robot_data_path("kinova"), "j2s6s200_end_effector",
                     fc.FlexibleLink(_TUBE, segments=4, tip_mass=0.1),
                     ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
                     package_dirs=[robot_data_package_dir()]).urdf


#: What each case is and the static load on it besides gravity: a tip force (N, world frame)
#: where gravity alone bends it little (a lateral link, a robot whose link stands upright).
#: The examples' loads: gravity bends each but the lateral strip on its hub (across gravity).
EXAMPLE_LOADS = {"hub_link": (0.0, 0.5, 0.0)}
CASES: dict[str, tuple[Callable[[], Any], tuple[float, float, float]]] = {
    **{f"example_{p.stem}": ((lambda p=p: load_spec(p)),
                             EXAMPLE_LOADS.get(p.stem, (0.0, 0.0, 0.0)))
       for p in sorted((REPO / "examples").glob("*.toml"))},
    "hub": (lambda: fc.FlexibleLink(_BEAM, segments=6, hub=fc.Hub(5e-3, damping=1e-3),
                                    tip_mass=0.1, damping_ratio=0.02), (0.0, 0.0, 0.0)),
    "uniform_lateral_hub": (lambda: fc.FlexibleLink(_BEAM, segments=5, layout="uniform",
                                                    plane="lateral", hub=fc.Hub(2e-3, axis="z")),
                            (0.0, 3.0, 0.0)),
    "spatial_axial": (lambda: fc.FlexibleLink(_ROD, segments=4, bending="spatial", axial=True,
                                              tip_mass=0.05), (0.0, -3.0, 0.0)),
    "spatial_rectangular": (lambda: fc.FlexibleLink(_BEAM, segments=6, bending="spatial",
                                                    tip_mass=0.1), (0.0, -0.05, 0.0)),
    "spliced_ur5": (_spliced_ur5, (3.0, 4.0, 0.0)),
    "attached_kinova": (_attached_kinova, (6.0, 8.0, 0.0)),
}


def _source(kind: str) -> Any:
    try:
        return CASES[kind][0]()
    except fc.errors.RobotDataNotFoundError:
        pytest.skip("example-robot-data is not installed (pip install example-robot-data)")


def _urdf(src: Any) -> str:
    return src if isinstance(src, str) else fc.urdf_string(src)


def _ign(*args: str) -> subprocess.CompletedProcess[str]:
    ign = require_tool("ign", "apt-get install ignition-tools libsdformat-dev")
    return subprocess.run([ign, "sdf", *args], capture_output=True, text=True, timeout=120)


@pytest.fixture(scope="module")
def converted(tmp_path_factory: pytest.TempPathFactory) -> Callable[[str], tuple[Any, str]]:
    """(source, SDFormat's conversion of its default URDF) for a case, made once."""
    cache: dict[str, tuple[Any, str]] = {}

    def get(kind: str) -> tuple[Any, str]:
        if kind not in cache:
            src = _source(kind)
            path = tmp_path_factory.mktemp(kind) / "model.urdf"
            path.write_text(_urdf(src))
            out = _ign("-p", str(path))
            assert out.returncode == 0, out.stderr
            cache[kind] = (src, out.stdout)
        return cache[kind]
    return get


# -- Gazebo ---------------------------------------------------------------------------------------
def _check_sdf_model(sdf: str, fm: Any) -> None:
    """Every movable joint of the URDF (a mimic joint too), its link, and flexchain's springs
    and dampers on them."""
    model = etree.fromstring(sdf.encode()).find("model")
    assert model is not None
    joints = {j.get("name"): j for j in model.findall("joint") if j.get("type") != "fixed"}
    links = {el.get("name") for el in model.findall("link")}
    movable = [j for j in etree.fromstring(fm.info.text.encode()).findall("joint")
               if j.get("type") != "fixed"]
    assert len(joints) == len(movable) >= fm.nv
    assert len(links) == len(movable) + 1                # the root and one per joint
    for name, k, d, r in zip(fm.joint_names, fm.stiffness, fm.damping, fm.q_ref, strict=True):
        joint = joints[name if name in joints else f"{name}_joint"]   # SDF's one namespace
        assert joint.findtext("child") in links
        dynamics = joint.find("axis/dynamics")
        assert float(dynamics.findtext("damping") or 0.0) == pytest.approx(d, rel=1e-15)
        assert float(dynamics.findtext("spring_stiffness") or 0.0) == pytest.approx(k, rel=1e-15)
        assert float(dynamics.findtext("spring_reference") or 0.0) == pytest.approx(r, abs=1e-15)
    # every link has a mass (Gazebo gives one without <inertial> 1 kg), and together the file's
    masses = [float(el.findtext("inertial/mass") or "nan") for el in model.findall("link")]
    assert min(masses) > 0.0
    assert math.fsum(masses) == pytest.approx(math.fsum(fm.info.masses.values()), rel=1e-12)


@pytest.mark.parametrize("kind", sorted(CASES))
def test_gazebo_reads_every_link_spring_and_damper_by_default(
        kind: str, converted: Callable[[str], tuple[Any, str]], tmp_path: Path) -> None:
    src, sdf = converted(kind)
    fm = fc.load(_urdf(src))
    _check_sdf_model(sdf, fm)
    urdf_path = tmp_path / "model.urdf"
    urdf_path.write_text(_urdf(src))
    ours = fc.write_sdf(src if not isinstance(src, str) else urdf_path, tmp_path / "model.sdf")
    for path in (urdf_path, ours):
        check = _ign("-k", str(path))
        assert check.returncode == 0 and "Valid" in check.stdout, check.stdout + check.stderr
    _check_sdf_model(ours.read_text(), fm)


# -- Drake ----------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def drake() -> Any:
    return require_module("pydrake.all", "test")


def _drake_plant(drake: Any, fmt: str, src: Any, converted_sdf: str) -> tuple[Any, Any]:
    """A continuous plant of the case read from ``fmt`` (gravity flexchain's), finalized."""
    from flexchain.export.drake import add_to_plant

    plant = drake.MultibodyPlant(0.0)
    if fmt == "urdf":
        instance = add_to_plant(_urdf(src), plant)
    else:
        text = fc.to_sdf(as_tree(_urdf(src))) if fmt == "sdf" else converted_sdf
        instance = drake.Parser(plant).AddModelsFromString(text, "sdf")[0]
        if "<parent>world</parent>" not in text:         # SDFormat's conversion is free
            root = etree.fromstring(text.encode()).find("model/link").get("name")
            plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(root, instance))
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -G])
    plant.Finalize()
    return plant, instance


def _drake_springs(drake: Any, plant: Any) -> np.ndarray:
    """Diagonal stiffness (N·m/rad, N/m) of Drake's own spring elements, by velocity index."""
    k = np.zeros(plant.num_velocities())
    for i in range(plant.num_force_elements()):
        element = plant.get_force_element(drake.ForceElementIndex(i))
        if isinstance(element, drake.RevoluteSpring):
            k[element.joint().velocity_start()] += element.default_stiffness()
        elif isinstance(element, drake.PrismaticSpring):
            k[element.joint().velocity_start()] += element.stiffness()
    return k


@pytest.mark.parametrize("fmt", ["urdf", "sdf", "gazebo"])
@pytest.mark.parametrize("kind", sorted(CASES))
def test_drake_statics_modes_and_mass_matrix_are_flexchains(
        drake: Any, kind: str, fmt: str, converted: Callable[[str], tuple[Any, str]]) -> None:
    src, converted_sdf = converted(kind)
    fm = fc.load(_urdf(src))
    plant, instance = _drake_plant(drake, fmt, src, converted_sdf)
    assert plant.num_velocities() == fm.nv
    index = np.array([plant.GetJointByName(n, instance).velocity_start() for n in fm.joint_names])
    el = np.asarray(fm.elastic, dtype=bool)
    ctx = plant.CreateDefaultContext()
    # the dampers Drake reads from the file
    damping = [plant.GetJointByName(n, instance).GetDamping(ctx) for n in fm.joint_names]
    assert np.allclose(damping, fm.damping, rtol=1e-15, atol=0)
    # M(q) at a random state: every mass and inertia (a hub's rotor, the motors' armature)
    q = np.random.default_rng(2).uniform(-0.5, 0.5, fm.nv)
    qd = np.zeros(plant.num_positions())
    qd[index] = q
    plant.SetPositions(ctx, qd)
    m_drake = plant.CalcMassMatrix(ctx)[np.ix_(index, index)]
    m_ours = fm.equations_of_motion(q, np.zeros(fm.nv)).M
    if fmt != "urdf":     # SDFormat has no rotor inertia: the motors' armature is left out
        m_ours = m_ours - np.diag(fm.model.armature)
    # measured <= 2e-12 relative (the UR5: its origins' rpy composed by two libraries)
    assert np.abs(m_drake - m_ours).max() <= 1e-10 * np.abs(m_ours).max()
    # statics under gravity: Drake's spring and gravity forces root-solved, motors held at zero
    forces = drake.MultibodyForces(plant)
    zero_v = np.zeros(plant.num_velocities())
    tip_frame = plant.GetFrameByName(fm.tip_frame, instance)
    tip_force = np.array(CASES[kind][1])

    def residual(qe: np.ndarray) -> np.ndarray:
        qd = np.zeros(plant.num_positions())
        qd[index[el]] = qe
        plant.SetPositions(ctx, qd)
        plant.CalcForceElementsContribution(ctx, forces)
        jac = plant.CalcJacobianTranslationalVelocity(
            ctx, drake.JacobianWrtVariable.kV, tip_frame, np.zeros(3), plant.world_frame(),
            plant.world_frame())
        return (plant.CalcInverseDynamics(ctx, zero_v, forces) - jac.T @ tip_force)[index[el]]

    sol = scipy.optimize.root(residual, np.zeros(int(el.sum())), method="hybr", tol=1e-14)
    assert np.abs(residual(sol.x)).max() < 1e-9
    tip = plant.CalcPointsPositions(ctx, tip_frame, np.zeros(3), plant.world_frame()).ravel()
    eq = fm.static_equilibrium(tip_force=tip_force, gravity=True)
    sag = np.linalg.norm(eq.tip_position - fm.tip_position(np.zeros(fm.nq)))
    assert sag > 1e-4                                      # it really bends (0.3-94 mm)
    assert np.linalg.norm(tip - eq.tip_position) <= REL * sag
    # natural frequencies of the straight shape from Drake's M and springs, motors locked
    plant.SetPositions(ctx, np.zeros(plant.num_positions()))
    mass = plant.CalcMassMatrix(ctx)[np.ix_(index, index)]
    k = _drake_springs(drake, plant)[index]
    w2 = scipy.linalg.eigh(np.diag(k[el]), mass[np.ix_(el, el)], eigvals_only=True)
    hz = np.sqrt(w2[:3]) / (2 * math.pi)
    assert np.allclose(hz, fm.natural_frequencies(3), rtol=REL, atol=0)


def test_drake_release_under_gravity_is_flexchains(drake: Any) -> None:
    # The paper's strip (N = 10, 0.2 kg payload) released straight under gravity for 0.5 s: a
    # 186 mm swing. Drake's radau3 at target accuracy 1e-3 (error-controlled) and flexchain's
    # default integrator at 1 ms, each against the truth within its own error: measured 6e-6
    # and 2e-4 of the peak excursion against a 0.1 ms trapezoidal reference
    # (benchmarks/bench_drake.py); the bound is the 1 % of the peak.
    from flexchain.export.drake import add_to_plant

    link = fc.FlexibleLink(fc.Beam.rectangular(0.5, 0.08, 0.001, 200e9, 7850.0), segments=10,
                           tip_mass=0.2)
    builder = drake.DiagramBuilder()
    plant = builder.AddSystem(drake.MultibodyPlant(0.0))
    instance = add_to_plant(link, plant)
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -G])
    plant.Finalize()
    logger = drake.LogVectorOutput(plant.get_state_output_port(), builder,
                                   {drake.TriggerType.kPerStep})
    sim = drake.Simulator(builder.Build())
    drake.ResetIntegratorFromFlags(sim, "radau3", 0.05).set_target_accuracy(1e-3)
    sim.AdvanceTo(0.5)
    log = logger.FindLog(sim.get_context())
    ctx = plant.CreateDefaultContext()
    frame = plant.GetFrameByName("tip", instance)
    tips = []
    for x in log.data().T:
        plant.SetPositions(ctx, x[: plant.num_positions()])
        tips.append(plant.CalcPointsPositions(ctx, frame, np.zeros(3), plant.world_frame()).ravel())
    traj = fc.build(link).simulate(0.5, dt=1e-3, gravity=True, progress=False)
    ours = np.column_stack([np.interp(log.sample_times(), traj.times, traj.tip_positions[:, i])
                            for i in range(3)])
    peak = float(np.linalg.norm(traj.tip_positions - traj.tip_positions[0], axis=1).max())
    assert peak > 0.15
    assert np.linalg.norm(np.array(tips) - ours, axis=1).max() <= 0.01 * peak


def test_add_to_plant_needs_a_plant_not_finalized(drake: Any) -> None:
    from flexchain.export.drake import add_to_plant

    plant = drake.MultibodyPlant(0.0)
    plant.Finalize()
    with pytest.raises(fc.errors.ExportError, match="not finalized"):
        add_to_plant(CASES["hub"][0](), plant)


def test_flexchain_imports_no_drake() -> None:
    import sys

    code = ("import sys, flexchain.export, flexchain.export.drake; "
            "print('pydrake' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


# -- MuJoCo ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("kind", sorted(CASES))
def test_mujoco_statics_and_modes_are_flexchains(kind: str) -> None:
    mujoco = require_module("mujoco", "mujoco")
    src = _source(kind)
    fm = fc.load(_urdf(src))
    m = fc.export.mjcf_model(as_tree(_urdf(src)))
    assert [m.joint(i).name for i in range(m.njnt)] == list(fm.joint_names)
    el = np.asarray(fm.elastic, dtype=bool)
    sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, fm.tip_frame)
    assert sid >= 0 and m.opt.gravity[2] == -G

    tip_force = np.array(CASES[kind][1])
    _, worst, mj_tip = mujoco_reference.equilibrium(mujoco, m, sid, tip_force, free=el)
    assert worst < 1e-9
    eq = fm.static_equilibrium(tip_force=tip_force, gravity=True)
    sag = np.linalg.norm(eq.tip_position - fm.tip_position(np.zeros(fm.nq)))
    assert sag > 1e-4
    assert np.linalg.norm(mj_tip - eq.tip_position) <= REL * sag
    mujoco.mj_forward(m, d := mujoco.MjData(m))
    mass = mujoco_reference.full_mass(mujoco, m, d)
    k = m.jnt_stiffness[m.dof_jntid]
    w2 = scipy.linalg.eigh(np.diag(k[el]), mass[np.ix_(el, el)], eigvals_only=True)
    assert np.allclose(np.sqrt(w2[:3]) / (2 * math.pi), fm.natural_frequencies(3), rtol=REL,
                       atol=0)
