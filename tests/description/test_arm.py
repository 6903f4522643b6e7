"""Arms: driven joints with rigid and flexible links, against beam theory and the single link."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

import flexchain as fc
from flexchain import Arm, DrivenJoint, RigidLink

G = fc.STANDARD_GRAVITY
BEAM = fc.Beam.rectangular(0.5, 0.02, 0.002, 200e9, 7850.0)


def _two_link(n: int = 50, payload: float = 0.0, **joint: float) -> Arm:
    return Arm((DrivenJoint("shoulder", "y", **joint), RigidLink("upper", 0.3, 1.2, radius=0.02),
                DrivenJoint("elbow", "y"), fc.FlexibleLink(BEAM, segments=n, name_prefix="fore_")),
               payload_mass=payload)


def test_urdf_names_metadata_and_round_trip(tmp_path) -> None:
    arm = _two_link(6, payload=0.1, rotor_inertia=2e-5, gear_ratio=100.0)
    path = fc.write_urdf(arm, tmp_path / "arm.urdf")
    assert yourdfpy.URDF.load(str(path)).validate()
    model = fc.load(path)
    assert model.arm == arm
    assert model.actuated_joint_names == ("shoulder", "elbow")
    assert model.joint_names[2:] == tuple(f"fore_j{i}" for i in range(1, 7))
    np.testing.assert_array_equal(model.selection, np.eye(model.nv)[:2])
    assert model.armature[0] == pytest.approx(100.0**2 * 2e-5)
    assert model.total_mass == pytest.approx(arm.total_mass, rel=1e-12)


def test_armature_enters_the_mass_matrix() -> None:
    model = fc.build(_two_link(4, rotor_inertia=3e-5, gear_ratio=50.0))
    bare = fc.build(_two_link(4))
    q = np.full(model.nv, 0.1)
    diff = pin.crba(model.model, model.data, q) - pin.crba(bare.model, bare.data, q)
    expected = np.zeros((model.nv, model.nv))
    expected[0, 0] = 50.0**2 * 3e-5
    np.testing.assert_allclose(np.triu(diff), expected, atol=1e-15)


@pytest.mark.parametrize("angles", [(0.0, 0.0), (-0.4, 0.9)])
def test_small_load_is_the_superposition_of_beam_pieces(angles: tuple[float, float]) -> None:
    model = fc.build(_two_link(50))
    q0 = model.neutral()
    q0[:2] = angles
    p = 1e-4 * BEAM.EI / BEAM.length**2                     # a small tip load
    eq = model.static_equilibrium(tip_force=(0.0, 0.0, -p), q0=q0, gravity=False)
    phi = sum(angles)                                      # inclination of the flexible link
    along = np.array([math.cos(phi), 0.0, -math.sin(phi)])
    across = np.array([-math.sin(phi), 0.0, -math.cos(phi)])  # "down" normal to the link
    length, ei = BEAM.length, BEAM.EI
    rigid_end = 0.3 * np.array([math.cos(angles[0]), 0.0, -math.sin(angles[0])])
    straight_tip = rigid_end + length * along
    d = eq.tip_position - straight_tip
    # rigid link + locked joints: only the flexible link bends, under the normal load P cos φ
    assert (d @ across) / (p * math.cos(phi) * length**3 / (3 * ei)) == pytest.approx(1.0, abs=1e-3)
    # the holding torque of each locked joint is minus the load's moment about its +y axis
    assert eq.actuator_torque[1] == pytest.approx(-p * (straight_tip - rigid_end)[0], rel=1e-3)
    assert eq.actuator_torque[0] == pytest.approx(-p * straight_tip[0], rel=1e-3)


def test_actuator_torques_hold_the_weight() -> None:
    # near the rigid limit (E × 1000: joint angles ~1e-7 rad), the torques are those of the
    # straight arm's weights
    stiff = fc.Beam.rectangular(0.5, 0.02, 0.02, 200e12, 7850.0)
    arm = Arm((DrivenJoint("shoulder", "y"), RigidLink("upper", 0.3, 1.2),
               DrivenJoint("elbow", "y"), fc.FlexibleLink(stiff, segments=10)),
              payload_mass=0.3)
    model = fc.build(arm)
    q0 = model.neutral()
    q0[:2] = (-0.4, 0.9)
    eq = model.static_equilibrium(q0=q0)
    phi = 0.5
    end1 = 0.3 * np.array([math.cos(-0.4), 0.0, -math.sin(-0.4)])
    along = np.array([math.cos(phi), 0.0, -math.sin(phi)])
    weights = [(1.2, 0.5 * end1), (stiff.mass, end1 + 0.25 * along), (0.3, end1 + 0.5 * along)]
    shoulder = -sum(m * G * c[0] for m, c in weights)
    elbow = -sum(m * G * (c - end1)[0] for m, c in weights[1:])
    assert eq.actuator_torque[0] == pytest.approx(shoulder, rel=1e-6)
    assert eq.actuator_torque[1] == pytest.approx(elbow, rel=1e-6)


def test_locked_clamped_frequency_is_the_single_link_one() -> None:
    model = fc.build(_two_link(30))
    single = fc.build(fc.FlexibleLink(BEAM, segments=30))
    f_arm = model.natural_frequencies(3, actuated="locked")
    f_one = single.natural_frequencies(3)
    np.testing.assert_allclose(f_arm, f_one, rtol=1e-9)
    beta = 1.87510407
    f1 = beta**2 * math.sqrt(BEAM.EI / (BEAM.mass_per_length * BEAM.length**4)) / (2 * math.pi)
    assert f_arm[0] / f1 == pytest.approx(1.0, abs=1e-3)


def test_free_joints_add_rigid_modes() -> None:
    model = fc.build(_two_link(10))
    locked = model.natural_frequencies(4, actuated="locked", gravity=False)
    free = model.natural_frequencies(4, actuated="free", gravity=False)
    assert free[0] == 0.0 and free[1] == 0.0              # the two joints spin freely
    assert free[2] > 0.0 and locked[0] > 0.0


def test_one_input_per_actuator() -> None:
    model = fc.build(_two_link(8))
    lin = model.linearize(outputs=("tip_z",), gravity=False)
    assert lin.inputs == ("hub_torque_shoulder", "hub_torque_elbow")
    assert lin.B.shape == (2 * model.nv, 2)


def test_joint_torque_work_equals_energy() -> None:
    arm = Arm((DrivenJoint("slew", "z", rotor_inertia=1e-4, gear_ratio=10.0),
               RigidLink("upper", 0.2, 0.5),
               DrivenJoint("elbow", "z", damping=0.0),
               fc.FlexibleLink(fc.Beam.rectangular(0.4, 0.002, 0.02, 200e9, 7850.0),
                               segments=6, plane="lateral", name_prefix="f_")))
    model = fc.build(arm)
    torque = np.array([0.05, 0.0])
    traj = model.simulate(0.3, dt=2e-4, torque=torque, gravity=False)
    q, v = traj.q[-1], traj.v[-1]
    kinetic, _, elastic = model.energy(q, v, gravity=False)
    # (Pinocchio's kinetic energy includes the rotor's ½ armature v²)
    work = torque @ q[:2]
    assert (kinetic + elastic) / work == pytest.approx(1.0, abs=2e-3)


def test_bad_arms_are_refused() -> None:
    link = fc.FlexibleLink(BEAM, segments=3)
    with pytest.raises(fc.errors.SpecError, match="parts"):
        Arm(())
    with pytest.raises(fc.errors.SpecError, match="followed by a link"):
        Arm((link, DrivenJoint("j")))
    with pytest.raises(fc.errors.SpecError, match="name_prefix"):
        Arm((DrivenJoint("a"), link, DrivenJoint("b"), link))
    with pytest.raises(fc.errors.SpecError, match="hub"):
        Arm((fc.FlexibleLink(BEAM, segments=3, hub=fc.Hub(1e-3)),))
    with pytest.raises(fc.errors.SpecError, match="gear_ratio"):
        DrivenJoint("j", gear_ratio=0.0)
    with pytest.raises(fc.errors.SpecError, match="axis"):
        DrivenJoint("j", axis=(0, 0, 0))
    with pytest.raises(fc.errors.SpecError, match="moves some mass"):
        Arm((DrivenJoint("j", "x"), RigidLink("r", 0.5, 0.0)))


def test_memory_refusal_names_the_largest_arm() -> None:
    arm = Arm((DrivenJoint("a"), fc.FlexibleLink(BEAM, segments=300, bending="spatial")))
    budget = fc.chain.memory.data_bytes(400)
    assert fc.chain.memory.model_dofs(arm) == 901
    n = fc.chain.memory.max_segments(arm, budget)
    assert fc.chain.memory.model_dofs(arm, n) <= 400 < fc.chain.memory.model_dofs(arm, n + 1)
    with pytest.raises(fc.errors.ModelTooLargeError, match=f"at most {n} segments"):
        fc.build(arm, max_memory=budget)


@pytest.mark.slow
def test_arm_toml_spec_through_the_cli(tmp_path) -> None:
    import subprocess
    import sys
    from pathlib import Path

    from flexchain.io.spec import load_spec

    spec = Path(__file__).resolve().parents[2] / "examples" / "two_link_arm.toml"
    arm = load_spec(spec)
    assert isinstance(arm, Arm) and [type(p).__name__ for p in arm.parts] == [
        "DrivenJoint", "FlexibleLink", "DrivenJoint", "FlexibleLink"]
    assert arm.joints[0].armature == pytest.approx(100.0**2 * 2e-5)

    def run(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "flexchain", *args], capture_output=True,
                              text=True, timeout=300, cwd=tmp_path)

    out = run("generate", str(spec), "-o", str(tmp_path / "arm.urdf"))
    assert out.returncode == 0, out.stderr
    assert fc.load(tmp_path / "arm.urdf").arm == arm
    for args in (("static", str(spec), "--json"), ("modes", str(spec), "--count", "3", "--json"),
                 ("view", str(spec), "--equilibrium", "--html", str(tmp_path / "arm.html"))):
        out = run(*args)
        assert out.returncode == 0, (args, out.stderr)
    assert (tmp_path / "arm.html").stat().st_size > 10_000


def test_bad_arm_toml_is_refused(tmp_path) -> None:
    from flexchain.io.spec import load_spec

    path = tmp_path / "bad.toml"
    path.write_text('[arm]\n[[part]]\ntype = "motor"\nname = "a"\n')
    with pytest.raises(fc.errors.SpecError, match="type"):
        load_spec(path)
    path.write_text('[[part]]\ntype = "joint"\nname = "a"\ncolour = 1\n[[part]]\ntype = "rigid"\n'
                    'name = "b"\nlength = 0.2\nmass = 1.0\n')
    with pytest.raises(fc.errors.SpecError, match="colour"):
        load_spec(path)


from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from strategies import beams  # noqa: E402


@st.composite
def arms(draw: st.DrawFn) -> Arm:
    parts: list = []
    for k in range(draw(st.integers(1, 3))):
        parts.append(DrivenJoint(f"m{k}", draw(st.sampled_from(["x", "y", "z"])),
                                 rotor_inertia=draw(st.floats(0.0, 1e-3)),
                                 gear_ratio=draw(st.floats(1.0, 100.0)),
                                 damping=draw(st.floats(0.0, 0.1))))
        if draw(st.booleans()):
            parts.append(RigidLink(f"r{k}", draw(st.floats(0.05, 0.5)), draw(st.floats(0.01, 2.0))))
        else:
            parts.append(fc.FlexibleLink(draw(beams()), segments=draw(st.integers(1, 4)),
                                         bending=draw(st.sampled_from(["planar", "spatial"])),
                                         axial=draw(st.booleans()), name_prefix=f"f{k}_",
                                         joint_damping=draw(st.floats(0.0, 0.01))))
    return Arm(tuple(parts), payload_mass=draw(st.floats(0.0, 1.0)))


@settings(max_examples=25, deadline=None)
@given(arm=arms(), seed=st.integers(0, 2**31))
def test_arm_round_trip_and_aba_inverts_rnea(arm: Arm, seed: int) -> None:
    model = fc.load(fc.urdf_string(arm))
    assert model.arm == arm
    assert model.nv == fc.chain.memory.model_dofs(arm) == arm.dofs
    assert model.total_mass == pytest.approx(arm.total_mass, rel=1e-9)
    rng = np.random.default_rng(seed)
    q, v, a = (rng.normal(scale=0.3, size=model.nv) for _ in range(3))
    load = dict(tip_force=(1.0, -2.0, 0.5), tip_moment=(0.1, 0.0, -0.2))
    tau = model.inverse_dynamics(q, v, a, **load)
    back = model.forward_dynamics(q, v, tau, **load)
    # Compared in torque space, where ABA is backward stable whatever the conditioning of M
    # (hypothesis draws 1e-7 kg links next to 1 kg payloads): ‖M(back − a)‖ ~ ε‖M‖‖a‖.
    again = model.inverse_dynamics(q, v, back, **load)
    m_norm = np.abs(pin.crba(model.model, model.data, q)).max()
    np.testing.assert_allclose(again, tau, rtol=0,
                               atol=1e-10 * (m_norm * np.abs(a).max() + np.abs(tau).max()))


@pytest.mark.slow
def test_arm_and_spatial_urdfs_pass_check_urdf_and_pinocchio(tmp_path) -> None:
    import subprocess

    from conftest import require_tool

    exe = require_tool("check_urdf", "apt-get install liburdfdom-tools")
    stepped = fc.SteppedBeam((fc.Beam.tube(0.1, 0.03, 0.02, 200e9, 7850.0),
                              fc.Beam.tube(0.4, 0.03, 0.026, 120e9, 1600.0)))
    arm = Arm((DrivenJoint("shoulder", (0.0, 0.6, 0.8), rotor_inertia=1e-5, gear_ratio=30.0),
               fc.FlexibleLink(stepped, segments=5, bending="spatial", axial=True,
                               name_prefix="a_"),
               DrivenJoint("elbow", "y", lower=-1.0, upper=2.0),
               RigidLink("wrist", 0.05, 0.1),
               fc.FlexibleLink(BEAM, segments=4, name_prefix="b_", tip_mass=0.05)),
              payload_mass=0.2)
    path = fc.write_urdf(arm, tmp_path / "arm.urdf")
    out = subprocess.run([exe, str(path)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and "Successfully Parsed XML" in out.stdout, out.stdout + out.stderr
    assert yourdfpy.URDF.load(str(path)).validate()
    model = pin.buildModelFromUrdf(str(path))
    assert model.nv == arm.dofs == 2 + 5 * 4 + 4
    text = path.read_text()
    assert '<joint name="a_j1_s" type="prismatic">' in text
    assert '<limit lower="-1.0" upper="2.0"' in text
