"""``flexchain export``, ``splice`` and ``attach`` run in-process, checked on the numbers they write.

``tests/cli/test_cli.py`` and the robot tests run these commands in subprocesses or through the
library; here ``flexchain.cli.main.main`` is called directly. Every
written file is read back with lxml (not with flexchain's reader) and its joint stiffnesses,
damping, masses, poses and options are compared with hand formulas from the beam's parameters:
bending k = E·I/l (I = w t³/12, l = L/N), Hencky pieces of L/(2N), L/N, …, L/(2N) carrying
ρ·w·t·(piece length), the payload at the tip. The printed summary line is compared with the same
formulas. Tolerances: 1e-12 relative (the file holds ``repr`` floats; the formulas differ from the
code's only by rounding), 1e-9 where an eigenvalue solve enters.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
from lxml import etree

import reference_beam as rb
import reference_planar as rp
from flexchain.cli.main import main
from flexchain.io.urdf_read import read_urdf

E, RHO, G = 200e9, 7850.0, 9.80665
W, T, L, N, TIP, DAMP = 0.03, 0.002, 0.4, 3, 0.05, 0.0125
EI = E * W * T**3 / 12
MU = RHO * W * T                                    # kg/m
REL = 1e-12

#: A small robot: a driven shoulder (about y) holds a 0.4 m rigid "arm" (2 kg, one mesh), which
#: ends at the driven wrist j2 (about z) holding a 0.5 kg hand; a second movable child, "side"
#: (about x, 0.2 m along), so that splicing "arm" needs --through. Every driven joint is limited.
_LIMIT = '<limit lower="-2" upper="2" effort="10" velocity="3"/>'
_INERTIAL = ('<inertial><origin xyz="{c} 0 0"/><mass value="{m}"/><inertia ixx="0.001" '
             'ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.003"/></inertial>')
ROBOT = f"""<robot name="r">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="arm"/>
    <axis xyz="0 1 0"/>{_LIMIT}</joint>
  <link name="arm">{_INERTIAL.format(c=0.2, m=2.0)}
    <visual><geometry><mesh filename="{{mesh}}"/></geometry></visual></link>
  <joint name="j2" type="revolute"><parent link="arm"/><child link="hand"/>
    <origin xyz="0.4 0 0"/><axis xyz="0 0 1"/>{_LIMIT}</joint>
  <link name="hand">{_INERTIAL.format(c=0.05, m=0.5)}</link>
  <joint name="side" type="revolute"><parent link="arm"/><child link="side_arm"/>
    <origin xyz="0.2 0 0"/><axis xyz="1 0 0"/>{_LIMIT}</joint>
  <link name="side_arm">{_INERTIAL.format(c=0.05, m=0.3)}</link>
</robot>"""
ROBOT_MASS, ARM_MASS, SPAN = 2.8, 2.0, 0.4


def _run(capsys, *args: object) -> str:
    assert main([str(a) for a in args]) == 0
    return capsys.readouterr().out


def _pieces(length: float, n: int) -> list[float]:
    """Hencky piece lengths, clamp to tip, m."""
    return [length / (2 * n)] + [length / n] * (n - 1) + [length / (2 * n)]


def _generate(tmp_path: Path, capsys, *extra: object, name: str = "link.urdf") -> Path:
    out = tmp_path / name
    _run(capsys, "generate", "--length", L, "--width", W, "--thickness", T, "--segments", N,
         "--tip-mass", TIP, "--joint-damping", DAMP, *extra, "-o", out)
    return out


def _robot(tmp_path: Path, mesh: str = "arm.stl") -> Path:
    (tmp_path / "arm.stl").write_text("solid arm\nendsolid arm\n")
    path = tmp_path / "robot.urdf"
    path.write_text(ROBOT.format(mesh=mesh))
    return path


def _xml(path: Path) -> etree._Element:
    return etree.parse(str(path)).getroot()


def _urdf_springs(root: etree._Element) -> dict[str, float]:
    return {g.get("reference"): float(g.findtext("springStiffness"))
            for g in root.findall("gazebo") if g.find("springStiffness") is not None}


def _urdf_masses(root: etree._Element) -> dict[str, float]:
    return {ln.get("name"): float(ln.find("inertial/mass").get("value"))
            for ln in root.findall("link") if ln.find("inertial/mass") is not None}


def _omega_max(n: int = N, tip: float = TIP) -> float:
    chain = rp.straight_chain(L, EI, MU, n, "hencky",
                              lambda m, l: rb.box_inertia(m, l, W, T)[1], tip)
    w2 = scipy.linalg.eigh(np.diag(chain.stiffness_vector()), chain.mass_matrix(np.zeros(n)),
                           eigvals_only=True)
    return math.sqrt(w2[-1])


# -- export ---------------------------------------------------------------------------------------
def _check_mjcf(root: etree._Element, length: float, n: int, tip: float, damping: float) -> None:
    hinges = root.findall(".//joint")
    assert [j.get("type") for j in hinges] == ["hinge"] * n
    for j in hinges:
        assert float(j.get("stiffness")) == pytest.approx(E * W * T**3 / 12 / (length / n), rel=REL)
        assert float(j.get("damping")) == pytest.approx(damping, rel=REL)
        assert float(j.get("springref")) == 0.0
    masses = {b.get("name"): float(b.find("inertial").get("mass"))
              for b in root.iter("body") if b.find("inertial") is not None}
    pieces = _pieces(length, n)
    expected = {"clamp": MU * pieces[0], **{f"seg{i}": MU * pieces[i] for i in range(1, n + 1)}}
    if tip:
        expected["tip"] = tip
    assert masses == pytest.approx(expected, rel=REL)


def test_export_mjcf_writes_the_springs_masses_and_options(tmp_path, capsys) -> None:
    urdf = _generate(tmp_path, capsys)
    out = tmp_path / "a.xml"
    line, step = _run(capsys, "export", urdf, "--format", "mjcf", "-o", out).splitlines()
    assert line == f"wrote {out} (mjcf, {N} joints, mass {MU * L + TIP:.6g} kg)"
    assert step.startswith("timestep = ") and "integrator = implicitfast" in step
    root = _xml(out)
    _check_mjcf(root, L, N, TIP, DAMP)
    opt = root.find("option")
    # the default step is half the explicit limit 2/ω_max of the planar chain
    assert float(opt.get("timestep")) == pytest.approx(1.0 / _omega_max(), rel=1e-9)
    assert opt.get("integrator") == "implicitfast"
    assert [float(v) for v in opt.get("gravity").split()] == [0.0, 0.0, -G]
    assert all(g.get("contype") == "0" and g.get("conaffinity") == "0" for g in root.iter("geom"))
    # every option that changes a number
    _run(capsys, "export", urdf, "--format", "mjcf", "--timestep", 2.5e-4, "--integrator", "RK4",
         "--no-gravity", "--contacts", "-o", out)
    opt = _xml(out).find("option")
    assert float(opt.get("timestep")) == 2.5e-4 and opt.get("integrator") == "RK4"
    assert [float(v) for v in opt.get("gravity").split()] == [0.0, 0.0, 0.0]
    pieces = [g for g in _xml(out).iter("geom") if g.get("name") in
              {"clamp_geom", *(f"seg{i}_geom" for i in range(1, N + 1))}]
    assert len(pieces) == N + 1
    assert all(g.get("contype") != "0" for g in pieces)       # MuJoCo's default: they collide


def test_export_mjcf_at_a_millisecond_step_says_what_it_costs(tmp_path, capsys) -> None:
    # 1 ms is far above this chain's explicit spring limit: the discrete integrator, and the
    # summary gives the first mode's frequency before and after
    out = tmp_path / "ms.xml"
    _, step = _run(capsys, "export", _generate(tmp_path, capsys), "--format", "mjcf",
                   "--timestep", "0.001", "-o", out).splitlines()
    option = _xml(out).find("option")
    assert (option.get("timestep"), option.get("integrator")) == ("0.001", "discrete")
    assert step.startswith("timestep = 0.001 s, integrator = discrete") and "stable" in step
    assert "mode 1: " in step and " Hz -> " in step


def test_export_from_a_toml_spec_uses_the_spec(tmp_path, capsys) -> None:
    # A spec different from the flags' defaults: its numbers must be the ones written.
    spec = tmp_path / "link.toml"
    spec.write_text(f'[beam]\nsection = "rectangular"\nlength = 0.3\nwidth = {W}\n'
                    f'thickness = {T}\nyoungs_modulus = {E}\ndensity = {RHO}\n'
                    f'[link]\nsegments = 2\ntip_mass = 0.0\njoint_damping = 0.02\n')
    for fmt in ("mjcf", "sdf", "urdf"):
        out = tmp_path / f"spec.{fmt}"
        line = _run(capsys, "export", spec, "--format", fmt, "-o", out).splitlines()[0]
        assert line == f"wrote {out} ({fmt}, 2 joints, mass {MU * 0.3:.6g} kg)"
    _check_mjcf(_xml(tmp_path / "spec.mjcf"), 0.3, 2, 0.0, 0.02)
    sdf = _xml(tmp_path / "spec.sdf")
    k = [float(j.findtext("axis/dynamics/spring_stiffness")) for j in sdf.iter("joint")
         if j.get("type") == "revolute"]
    assert k == pytest.approx([EI / 0.15] * 2, rel=REL)
    urdf = _xml(tmp_path / "spec.urdf")
    assert list(_urdf_springs(urdf).values()) == pytest.approx([EI / 0.15] * 2, rel=REL)


def test_export_sdf_writes_the_springs_masses_and_the_world_joint(tmp_path, capsys) -> None:
    urdf = _generate(tmp_path, capsys)
    out = tmp_path / "a.sdf"
    line = _run(capsys, "export", urdf, "--format", "sdf", "-o", out)
    assert line == f"wrote {out} (sdf, {N} joints, mass {MU * L + TIP:.6g} kg)\n"
    model = _xml(out).find("model")
    revolute = [j for j in model.findall("joint") if j.get("type") == "revolute"]
    assert len(revolute) == N
    for j in revolute:
        assert float(j.findtext("axis/dynamics/spring_stiffness")) == pytest.approx(EI / (L / N),
                                                                                   rel=REL)
        assert float(j.findtext("axis/dynamics/damping")) == pytest.approx(DAMP, rel=REL)
    # fixed bodies are merged into their parent link: the clamp piece into the base, the
    # payload into the last segment
    pieces = _pieces(L, N)
    masses = {ln.get("name"): float(ln.findtext("inertial/mass")) for ln in model.findall("link")}
    assert masses == pytest.approx({"base": MU * pieces[0],
                                    **{f"seg{i}": MU * pieces[i] for i in range(1, N)},
                                    f"seg{N}": MU * pieces[N] + TIP}, rel=REL)
    fixed = [(j.findtext("parent"), j.findtext("child")) for j in model.findall("joint")
             if j.get("type") == "fixed"]
    assert fixed == [("world", "base")]                    # the default for SDF: fixed to world
    for flag, world in (("--world", True), ("--no-world", False)):
        _run(capsys, "export", urdf, "--format", "sdf", flag, "-o", out)
        parents = [j.findtext("parent") for j in _xml(out).find("model").findall("joint")]
        assert ("world" in parents) is world


def test_export_urdf_world_and_gazebo_masses(tmp_path, capsys) -> None:
    urdf = _generate(tmp_path, capsys)
    out = tmp_path / "b.urdf"
    line = _run(capsys, "export", urdf, "--format", "urdf", "-o", out)
    assert line == f"wrote {out} (urdf, {N} joints, mass {MU * L + TIP:.6g} kg)\n"
    root = _xml(out)
    assert list(_urdf_springs(root).values()) == pytest.approx([EI / (L / N)] * N, rel=REL)
    assert "world" not in {ln.get("name") for ln in root.findall("link")}   # default: no world
    _run(capsys, "export", urdf, "--format", "urdf", "--world", "-o", out)
    root = _xml(out)
    assert "world" in {ln.get("name") for ln in root.findall("link")}
    assert [j.find("parent").get("link") for j in root.findall("joint")
            if j.find("child").get("link") == "base"] == ["world"]
    # by default a spatial node's two massless bodies each get 1 % of the segment's mass, moved
    # from it (N = 1: the clamp and the segment each stand for L/2); --no-gazebo: none
    spatial = _generate(tmp_path, capsys, "--segments", 1, "--bending", "spatial", "--no-gazebo",
                        name="s.urdf")
    _run(capsys, "export", spatial, "--format", "urdf", "--no-gazebo", "-o", out)
    assert set(_urdf_masses(_xml(out))) == {"clamp", "seg1", "tip"}
    _run(capsys, "export", spatial, "--format", "urdf", "-o", out)     # the default
    half = MU * L / 2
    assert _urdf_masses(_xml(out)) == pytest.approx(
        {"clamp": half, "seg1": 0.98 * half, "j1_a": 0.01 * half, "j1_b": 0.01 * half,
         "tip": TIP}, rel=REL)


def test_export_of_a_spliced_robot_names_what_is_left_out(tmp_path, capsys) -> None:
    spliced = tmp_path / "spliced.urdf"
    _run(capsys, "splice", _robot(tmp_path), "--link", "arm", "--through", "j2", "--length", SPAN,
         "--width", W, "--thickness", T, "--segments", N, "--keep-visuals", "-o", spliced)
    mass = ROBOT_MASS - ARM_MASS + MU * SPAN
    out = tmp_path / "r.xml"
    line = _run(capsys, "export", spliced, "--format", "mjcf", "-o", out).splitlines()[0]
    assert line == f"wrote {out} (mjcf, {N + 3} joints, mass {mass:.6g} kg)"
    # MJCF keeps the STL mesh (beside the URDF) and the driven joints' limits
    assert [m.get("file") for m in _xml(out).iter("mesh")] == [str(tmp_path / "arm.stl")]
    assert {j.get("name"): j.get("range") for j in _xml(out).iter("joint")
            if j.get("limited") == "true"} == {"j1": "-2.0 2.0", "j2": "-2.0 2.0",
                                               "side": "-2.0 2.0"}
    k = {j.get("name"): float(j.get("stiffness", 0.0)) for j in _xml(out).iter("joint")}
    assert k == pytest.approx({"j1": 0.0, "j2": 0.0, "side": 0.0,
                               **{f"flex_j{i}": EI / (SPAN / N) for i in range(1, N + 1)}},
                              rel=REL)
    line = _run(capsys, "export", spliced, "--format", "sdf", "-o", tmp_path / "r.sdf")
    assert line.endswith(f"(sdf, {N + 3} joints, mass {mass:.6g} kg; not exported: "
                         "1 mesh visuals/collisions)\n")
    # no joint origin of this spliced robot is rotated, so it can be re-rendered as URDF
    line = _run(capsys, "export", spliced, "--format", "urdf", "-o", tmp_path / "r.urdf")
    assert line == f"wrote {tmp_path / 'r.urdf'} (urdf, {N + 3} joints, mass {mass:.6g} kg)\n"


def test_export_urdf_of_rotated_origins_is_refused_with_the_reason(tmp_path, capsys) -> None:
    attached = tmp_path / "attached.urdf"
    _run(capsys, "attach", _robot(tmp_path), "--parent", "hand", "--rpy", 0, 0.3, 0,
         "--segments", 2, "-o", attached)
    out = tmp_path / "x.urdf"
    assert main(["export", str(attached), "--format", "urdf", "-o", str(out)]) == 1
    assert capsys.readouterr().err == (
        "flexchain: error: this URDF has rotated joint origins, which flexchain's URDF writer "
        "cannot render from a URDF read back (a spliced robot's URDF already is the URDF: use "
        "it as is)\n")
    assert not out.exists()


# -- splice ---------------------------------------------------------------------------------------
def _mount(root: etree._Element, parent: str) -> etree._Element:
    """The fixed joint that holds the flexible link's root body below ``parent``."""
    (joint,) = [j for j in root.findall("joint") if j.get("type") == "fixed"
                and j.find("parent").get("link") == parent]
    return joint


def _origin(joint: etree._Element) -> tuple[list[float], list[float]]:
    o = joint.find("origin")
    if o is None:
        return [0.0] * 3, [0.0] * 3
    return ([float(v) for v in o.get("xyz", "0 0 0").split()],
            [float(v) for v in o.get("rpy", "0 0 0").split()])


def test_splice_writes_the_beam_of_the_span(tmp_path, capsys) -> None:
    robot, out = _robot(tmp_path), tmp_path / "s.urdf"
    # --length 0.5 is replaced by the span 0.4 m: no Python warning escapes the command
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        line = _run(capsys, "splice", robot, "--link", "arm", "--through", "j2", "--length", 0.5,
                    "--width", W, "--thickness", T, "--segments", N, "--tip-mass", TIP,
                    "-o", out)
    mass = ROBOT_MASS - ARM_MASS + MU * SPAN + TIP
    assert line.startswith(f"wrote {out}: replaced 'arm' by a flexible link of {N} elastic "
                           f"joints, {SPAN:.6g} m long (the spec's 0.5 m replaced")
    assert line.endswith(f"total mass {ROBOT_MASS:.6g} -> {mass:.6g} kg; j2 now hangs on "
                         f"'flex_tip'; side now hangs on 'flex_seg2'\n")
    root = _xml(out)
    movable = [j.get("name") for j in root.findall("joint") if j.get("type") != "fixed"]
    assert sorted(movable) == sorted(["j1", "j2", "side", *(f"flex_j{i}" for i in range(1, N + 1))])
    assert _urdf_springs(root) == pytest.approx(
        {f"flex_j{i}": EI / (SPAN / N) for i in range(1, N + 1)}, rel=REL)
    pieces = _pieces(SPAN, N)
    masses = _urdf_masses(root)
    assert "arm" not in masses                                  # --mass beam: the link's 2 kg go
    assert {k: v for k, v in masses.items() if k.startswith("flex_")} == pytest.approx(
        {"flex_clamp": MU * pieces[0], **{f"flex_seg{i}": MU * pieces[i] for i in range(1, N + 1)},
         "flex_tip": TIP}, rel=REL)
    assert math.fsum(masses.values()) == pytest.approx(mass, rel=REL)
    assert root.find("link[@name='arm']/visual") is None        # the rigid link's mesh dropped
    # default bending axis: the shoulder's (y), so the beam frame is the link's frame
    xyz, rpy = _origin(_mount(root, "arm"))
    assert xyz == [0.0] * 3 and rpy == pytest.approx([0.0] * 3, abs=1e-15)


def test_splice_options(tmp_path, capsys) -> None:
    robot, out = _robot(tmp_path), tmp_path / "s.urdf"
    common = ("splice", robot, "--link", "arm", "--through", "j2", "--length", SPAN, "--width", W,
              "--thickness", T, "--segments", N, "-o", out)
    # the link has two movable children: without --through the command refuses
    assert main([str(a) for a in common[:4]] + ["-o", str(out)]) == 1
    assert "through" in capsys.readouterr().err
    # --bending-axis z: the beam's y is the link's z, so the clamp is turned +90° about x
    _run(capsys, *common, "--bending-axis", 0, 0, 1)
    xyz, rpy = _origin(_mount(_xml(out), "arm"))
    assert rpy == pytest.approx([math.pi / 2, 0.0, 0.0], abs=1e-12)
    # --mass keep: the link's 2 kg spread over the pieces in proportion to length
    _run(capsys, *common, "--mass", "keep")
    masses = read_urdf(out).masses   # the spec's: Gazebo's point mass on the tip given back
    assert "arm" not in masses
    pieces = _pieces(SPAN, N)
    assert [masses[f"flex_seg{i}"] for i in range(N + 1) if i] == pytest.approx(
        [ARM_MASS * p / SPAN for p in pieces[1:]], rel=REL)
    assert masses["flex_clamp"] == pytest.approx(ARM_MASS * pieces[0] / SPAN, rel=REL)
    # --distribution tip: all of it at the tip, the pieces massless
    line = _run(capsys, *common, "--mass", "keep", "--distribution", "tip")
    assert "the link's mass kept (tip)" in line
    masses = _urdf_masses(_xml(out))
    assert masses["flex_tip"] == pytest.approx(ARM_MASS, rel=REL)
    assert all(masses.get(f"flex_seg{i}", 0.0) == 0.0 for i in range(1, N + 1))
    # --keep-visuals keeps the rigid link's mesh; --prefix names everything added
    _run(capsys, *common, "--keep-visuals", "--prefix", "fore_")
    root = _xml(out)
    assert root.find("link[@name='arm']/visual/geometry/mesh") is not None
    assert set(_urdf_springs(root)) == {f"fore_j{i}" for i in range(1, N + 1)}


def test_splice_from_a_spec_file(tmp_path, capsys) -> None:
    spec = tmp_path / "fore.toml"
    spec.write_text(f'[beam]\nsection = "circular"\nlength = {SPAN}\ndiameter = 0.01\n'
                    f'youngs_modulus = 7e10\ndensity = 2700.0\n[link]\nsegments = 2\n')
    out = tmp_path / "s.urdf"
    _run(capsys, "splice", _robot(tmp_path), "--link", "arm", "--through", "j2", "--spec", spec,
         "-o", out)
    k = 7e10 * math.pi * 0.01**4 / 64 / (SPAN / 2)
    assert _urdf_springs(_xml(out)) == pytest.approx({"flex_j1": k, "flex_j2": k}, rel=REL)


def test_package_dirs_are_checked_when_given(tmp_path, capsys) -> None:
    robot = _robot(tmp_path, mesh="package://pkg/arm.stl")
    (tmp_path / "share" / "pkg").mkdir(parents=True)
    (tmp_path / "share" / "pkg" / "arm.stl").write_text("solid arm\nendsolid arm\n")
    (tmp_path / "empty").mkdir()
    for cmd in (("splice", "--link", "arm", "--through", "j2"), ("attach", "--parent", "hand")):
        out = tmp_path / f"{cmd[0]}.urdf"
        args = [cmd[0], str(robot), *cmd[1:], "--segments", "2", "-o", str(out)]
        assert main(args + ["--package-dir", str(tmp_path / "empty")]) == 1
        assert "package://pkg/arm.stl" in capsys.readouterr().err and not out.exists()
        assert main(args + ["--package-dir", str(tmp_path / "share")]) == 0
        assert capsys.readouterr().out.startswith(f"wrote {out}: ")


# -- attach ---------------------------------------------------------------------------------------
def test_attach_writes_the_link_at_the_pose(tmp_path, capsys) -> None:
    out = tmp_path / "a.urdf"
    line = _run(capsys, "attach", _robot(tmp_path), "--parent", "hand", "--xyz", 0.01, 0.02, 0.03,
                "--rpy", 0.1, 0.2, 0.3, "--length", L, "--width", W, "--thickness", T,
                "--segments", N, "--tip-mass", TIP, "--prefix", "probe_", "-o", out)
    mass = ROBOT_MASS + MU * L + TIP
    assert line == (f"wrote {out}: attached {N} elastic joints below 'hand' (names prefixed "
                    f"'probe_'); beam {MU * L:.6g} kg and payload {TIP:.6g} kg added: total mass "
                    f"{ROBOT_MASS:.6g} -> {mass:.6g} kg\n")
    root = _xml(out)
    xyz, rpy = _origin(_mount(root, "hand"))
    assert xyz == pytest.approx([0.01, 0.02, 0.03], abs=1e-15)
    assert rpy == pytest.approx([0.1, 0.2, 0.3], abs=1e-12)
    movable = [j.get("name") for j in root.findall("joint") if j.get("type") != "fixed"]
    assert len(movable) == 3 + N
    assert _urdf_springs(root) == pytest.approx(
        {f"probe_j{i}": EI / (L / N) for i in range(1, N + 1)}, rel=REL)
    pieces = _pieces(L, N)
    masses = _urdf_masses(root)
    assert {k: v for k, v in masses.items() if k.startswith("probe_")} == pytest.approx(
        {"probe_clamp": MU * pieces[0], **{f"probe_seg{i}": MU * pieces[i] for i in range(1, N + 1)},
         "probe_tip": TIP}, rel=REL)
    assert masses["arm"] == ARM_MASS                          # attach adds, removes nothing
    assert math.fsum(masses.values()) == pytest.approx(mass, rel=REL)


def test_attach_from_a_spec_file(tmp_path, capsys) -> None:
    spec = tmp_path / "probe.toml"
    spec.write_text('[beam]\nsection = "circular"\nlength = 0.25\ndiameter = 0.006\n'
                    'youngs_modulus = 2e11\ndensity = 7850.0\n[link]\nsegments = 2\n'
                    'name_prefix = "p_"\n')
    out = tmp_path / "a.urdf"
    _run(capsys, "attach", _robot(tmp_path), "--parent", "hand", "--spec", spec, "-o", out)
    k = 2e11 * math.pi * 0.006**4 / 64 / 0.125
    assert _urdf_springs(_xml(out)) == pytest.approx({"p_j1": k, "p_j2": k}, rel=REL)


# -- generate and static options, argparse errors, Ctrl-C, the simulate keywords --------------------
def test_generate_from_a_spec_uses_the_spec_and_prints_its_mass(tmp_path, capsys) -> None:
    # A link spec: its (non-default) numbers must be the ones written and printed.
    spec = tmp_path / "link.toml"
    spec.write_text(f'[beam]\nsection = "rectangular"\nlength = 0.3\nwidth = {W}\n'
                    f'thickness = {T}\nyoungs_modulus = {E}\ndensity = {RHO}\n'
                    f'[link]\nsegments = 2\ntip_mass = {TIP}\n')
    out = tmp_path / "spec.urdf"
    line = _run(capsys, "generate", spec, "-o", out)
    assert line == (f"wrote {out} (2 segments, hencky layout, k = {EI / 0.15:.6g} N*m/rad per "
                    f"joint, mass {MU * 0.3 + TIP:.6g} kg)\n")
    root = _xml(out)
    assert list(_urdf_springs(root).values()) == pytest.approx([EI / 0.15] * 2, rel=REL)
    assert math.fsum(_urdf_masses(root).values()) == pytest.approx(MU * 0.3 + TIP, rel=REL)
    # An arm spec (one driven joint, one flexible part, a payload): the "mass only" summary.
    arm = tmp_path / "arm.toml"
    arm.write_text(f'[arm]\nname = "a"\npayload_mass = 0.2\n[[part]]\ntype = "joint"\n'
                   f'name = "shoulder"\naxis = "y"\n[[part]]\ntype = "flexible"\n[part.beam]\n'
                   f'section = "rectangular"\nlength = 0.3\nwidth = {W}\nthickness = {T}\n'
                   f'youngs_modulus = {E}\ndensity = {RHO}\n[part.link]\nsegments = 2\n')
    out = tmp_path / "arm.urdf"
    line = _run(capsys, "generate", arm, "-o", out)
    assert line == f"wrote {out} (mass {MU * 0.3 + 0.2:.6g} kg)\n"
    root = _xml(out)
    assert list(_urdf_springs(root).values()) == pytest.approx([EI / 0.15] * 2, rel=REL)
    assert math.fsum(_urdf_masses(root).values()) == pytest.approx(MU * 0.3 + 0.2, rel=REL)


def test_generate_output_is_checked_before_work_and_named(tmp_path, capsys) -> None:
    out = tmp_path / "missing" / "link.urdf"
    assert main(["generate", "--segments", "2", "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("flexchain: error: ") and "--output" in err and "missing" in err
    assert not out.parent.exists()
    with pytest.raises(SystemExit) as exc:          # an empty path is an argparse error
        main(["generate", "--segments", "2", "-o", ""])
    assert exc.value.code == 2
    assert "-o/--output" in capsys.readouterr().err


def test_static_json_has_the_solver_keys_and_tip_frame_is_honoured(tmp_path, capsys) -> None:
    import json

    urdf = _generate(tmp_path, capsys)
    res = json.loads(_run(capsys, "static", urdf, "--json"))        # under gravity
    assert res["load_steps"] >= 1 and 0.0 < res["tolerance"] < 1e-6
    assert res["residual_norm"] <= res["tolerance"]
    res = json.loads(_run(capsys, "static", urdf, "--no-gravity", "--json"))
    assert res["tip_position"] == pytest.approx([L, 0.0, 0.0], abs=1e-15)
    # the frame of the first segment, at the first Hencky node x = L/(2N), unloaded
    res = json.loads(_run(capsys, "static", urdf, "--no-gravity", "--json", "--tip-frame", "seg1"))
    assert res["tip_position"] == pytest.approx([L / (2 * N), 0.0, 0.0], abs=1e-15)


def test_tip_moment_defaults_to_zero(tmp_path, capsys) -> None:
    import json

    # Unloaded without gravity, a link stays straight: tip at (L, 0, 0), no rotation. (A
    # spatial link, where a default moment about x would show as twist, cannot be checked
    # through ``static`` yet: load_frame.py looks up planar joint names and raises IndexError.)
    urdf = _generate(tmp_path, capsys)
    res = json.loads(_run(capsys, "static", urdf, "--no-gravity", "--json"))
    assert res["tip_rotation_vector"] == [0.0, 0.0, 0.0]
    from flexchain.cli.main import build_parser

    for cmd in (["static", "x.urdf"], ["view", "x.urdf"], ["simulate", "x.urdf", "--duration",
                                                           "1", "-o", "x.npz"]):
        args = build_parser().parse_args(cmd)
        assert tuple(args.tip_moment) == (0.0, 0.0, 0.0), cmd


@pytest.mark.parametrize("argv", [
    ["generate", "--plane", "diagonal", "-o", "x.urdf"],
    ["view", "x.urdf", "--reference", "timoshenko"],
    ["export", "x.urdf", "--format", "mjcf", "--integrator", "euler", "-o", "x.xml"],
    ["simulate", "x.urdf", "-o", "x.npz"],                       # no --duration
    ["attach", "r.urdf", "--segments", "2", "-o", "x.urdf"],    # no --parent
    ["generate", "--verbose=yes", "-o", "x.urdf"],           # --verbose takes no value
])
def test_invalid_or_missing_options_are_argparse_errors(tmp_path, capsys, argv) -> None:
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert "error:" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_flags_parse_to_their_values() -> None:
    from flexchain.cli.main import build_parser

    p = build_parser()
    a = p.parse_args(["view", "x.urdf", "--equilibrium", "--html", "v.html", "--package-dir", "d1",
                      "--package-dir", "d2", "--reference", "both"])
    assert a.equilibrium is True and a.html == Path("v.html") and a.package_dir == ["d1", "d2"]
    assert a.reference == "both"
    assert p.parse_args(["view", "x.urdf"]).equilibrium is False
    assert p.parse_args(["--verbose", "generate", "-o", "x"]).verbose is True
    assert p.parse_args(["generate", "-o", "x", "--verbose"]).verbose is True
    assert p.parse_args(["generate", "-o", "x"]).verbose is False
    assert p.parse_args(["generate", "-o", "x", "--plane", "lateral"]).plane == "lateral"
    assert p.parse_args(["simulate", "x.urdf", "--duration", "0.5", "-o", "x.npz",
                         "--rho-inf", "0.5"]).rho_inf == 0.5
    for choice in ("none", "euler-bernoulli", "elastica", "both"):
        assert p.parse_args(["view", "x.urdf", "--reference", choice]).reference == choice


def test_export_euler_integrator_is_written(tmp_path, capsys) -> None:
    urdf = _generate(tmp_path, capsys)
    out = tmp_path / "e.xml"
    _run(capsys, "export", urdf, "--format", "mjcf", "--integrator", "Euler", "-o", out)
    assert _xml(out).find("option").get("integrator") == "Euler"


def test_ctrl_c_reports_on_stderr_what_was_not_written(tmp_path, capsys, monkeypatch) -> None:
    import flexchain.cli.main as cli

    def interrupted(a):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "cmd_generate", interrupted)
    out = tmp_path / "link.urdf"
    assert cli.main(["generate", "-o", str(out)]) == 130
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err == (f"flexchain: interrupted (Ctrl-C): nothing was written to "
                            f"{str(out)!r}\n")


def test_static_of_a_spatial_link_bends_both_ways_as_theory_says(tmp_path, capsys) -> None:
    # A spatial link (bending about y and z, torsion about x at each node) under a small tip
    # force in y and z. Beam theory: w_y = F_y L³/(3 E I_z), w_z = F_z L³/(3 E I_y), with
    # I_z = t w³/12 and I_y = w t³/12. The Hencky chain's linear tip deflection under a tip load
    # is exactly PL³/(3EI)·(1 − 1/(4N²)) (Σ over the joints at (i − ½)l of P(L − xᵢ)²·l/EI).
    # (This command crashed with an IndexError on spatial links: it looked up planar joint
    # names; and its beam theory ignored the lateral bending.)
    import json
    n, fy, fz = 4, 0.01, -0.01
    out = tmp_path / "s.urdf"
    _run(capsys, "generate", "--length", L, "--width", W, "--thickness", T, "--segments", n,
         "--bending", "spatial", "-o", out)
    data = json.loads(_run(capsys, "static", out, "--no-gravity", "--tip-force", 0, fy, fz,
                           "--json"))
    e = 200e9
    i_z, i_y = T * W**3 / 12, W * T**3 / 12
    theory = [0.0, fy * L**3 / (3 * e * i_z), fz * L**3 / (3 * e * i_y)]
    np.testing.assert_allclose(data["euler_bernoulli_local"], theory, rtol=1e-9, atol=1e-15)
    hencky = 1 - 1 / (4 * n**2)
    local = data["link_end_displacement_local"]
    # nonlinearity: deflection/L ≈ 1e-3 here, its relative effect ~1e-6; bound 1e-4
    assert local[1] == pytest.approx(hencky * theory[1], rel=1e-4)
    assert local[2] == pytest.approx(hencky * theory[2], rel=1e-4)


