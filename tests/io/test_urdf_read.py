"""Loading refuses bad, hostile and oversized URDFs with clear errors, quickly; metadata reads back.

The metadata tests read a file whose content is known by construction (a spec written with
explicit numbers, then an attribute removed or a part changed by hand) and check what comes
back against those numbers, or the refusal against the named field.
"""

from __future__ import annotations

import math
import re
import resource
import subprocess
import sys
import time
from pathlib import Path

import pytest

import flexchain as fc

BILLION_LAUGHS = """<?xml version="1.0"?>
<!DOCTYPE lolz [
 <!ENTITY lol "lol">
 <!ENTITY lol2 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">
 <!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">
 <!ENTITY lol4 "&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;">
 <!ENTITY lol5 "&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;">
 <!ENTITY lol6 "&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;">
 <!ENTITY lol7 "&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;">
 <!ENTITY lol8 "&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;">
 <!ENTITY lol9 "&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;">
]>
<robot name="&lol9;"><link name="base"/></robot>
"""


def _xxe(secret: Path) -> str:
    return f"""<?xml version="1.0"?>
<!DOCTYPE robot [ <!ENTITY secret SYSTEM "file://{secret}"> ]>
<robot name="x">
  <link name="base"/><link name="a"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <gazebo reference="j1"><springStiffness>&secret;</springStiffness></gazebo>
</robot>
"""


def test_billion_laughs_is_refused_fast_and_small() -> None:
    fc.load(fc.urdf_string(fc.FlexibleLink(fc.Beam.rectangular(0.5, 0.08, 0.001, 200e9, 7850.0),
                                           segments=2)))   # the reader's imports, not measured
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    start = time.perf_counter()
    with pytest.raises(fc.errors.URDFError, match="DTD|entity"):
        fc.load(BILLION_LAUGHS)
    assert time.perf_counter() - start < 1.0
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before < 50_000  # KiB


def test_external_entity_does_not_leak_file(tmp_path: Path) -> None:
    secret = tmp_path / "secret.txt"
    secret.write_text("TOP-SECRET-12345")
    with pytest.raises(fc.errors.URDFError) as info:
        fc.load(_xxe(secret))
    assert "TOP-SECRET" not in str(info.value)
    path = tmp_path / "x.urdf"
    path.write_text(_xxe(secret))
    with pytest.raises(fc.errors.URDFError) as info:
        fc.read_urdf(path)
    assert "TOP-SECRET" not in str(info.value)


def test_malformed_xml() -> None:
    with pytest.raises(fc.errors.URDFError, match="malformed"):
        fc.load("<robot name='x'><link name='a'></robot>")


def test_not_a_robot() -> None:
    with pytest.raises(fc.errors.URDFError, match="root element"):
        fc.load("<sdf version='1.6'/>")


def test_urdf_without_springs(paper_beam: fc.Beam) -> None:
    text = fc.urdf_string(fc.FlexibleLink(paper_beam, segments=3))
    start = text.index("  <gazebo")
    stripped = text[:start] + text[text.index("</robot>"):]
    with pytest.raises(fc.errors.URDFError, match="no flexchain springs"):
        fc.load(stripped)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(fc.errors.URDFError, match="not found") as info:
        fc.load(tmp_path / "nope.urdf")
    assert isinstance(info.value, FileNotFoundError)


def test_negative_stiffness_in_file(paper_beam: fc.Beam) -> None:
    text = fc.urdf_string(fc.FlexibleLink(paper_beam, segments=2))
    k = repr(paper_beam.EI / 0.25)
    with pytest.raises(fc.errors.URDFError, match="negative"):
        fc.load(text.replace(f"<springStiffness>{k}", f"<springStiffness>-{k}", 1))
    with pytest.raises(fc.errors.URDFError, match="not a number"):
        fc.load(text.replace(f"<springStiffness>{k}", "<springStiffness>stiff", 1))


def test_spring_on_unknown_joint(paper_beam: fc.Beam) -> None:
    text = fc.urdf_string(fc.FlexibleLink(paper_beam, segments=2))
    with pytest.raises(fc.errors.URDFError, match="not a revolute"):
        fc.load(text.replace('<gazebo reference="j2">', '<gazebo reference="j99">'))


def test_continuous_joint_refused(paper_beam: fc.Beam) -> None:
    text = fc.urdf_string(fc.FlexibleLink(paper_beam, segments=2))
    with pytest.raises(fc.errors.URDFError, match="continuous"):
        fc.load(text.replace('name="j1" type="revolute"', 'name="j1" type="continuous"'))


def test_hand_written_urdf_without_metadata() -> None:
    text = """<robot name="two">
      <link name="base"/>
      <link name="a"><inertial><mass value="1"/><inertia ixx="1e-3" iyy="1e-3" izz="1e-3"
        ixy="0" ixz="0" iyz="0"/></inertial></link>
      <joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
        <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
      <gazebo reference="j1"><springStiffness>10</springStiffness></gazebo>
    </robot>"""
    model = fc.load(text)
    assert model.tip_frame == "a" and model.stiffness.tolist() == [10.0]
    assert model.links == ()


def test_oversized_model_refused_before_allocation(paper_beam: fc.Beam) -> None:
    # nv = 3000 would need 64·3000³ B ≈ 1.7 TB for Pinocchio's Data: refused, fast.
    link = fc.FlexibleLink(paper_beam, segments=3000)
    start = time.perf_counter()
    with pytest.raises(fc.errors.ModelTooLargeError) as info:
        fc.build(link)
    assert time.perf_counter() - start < 2.0
    message = str(info.value)
    assert "nv = 3000" in message and "GiB" in message and "#2949" in message
    assert info.value.required_bytes == fc.chain.memory.data_bytes(3000)
    # the same check guards load() of a file
    with pytest.raises(fc.errors.ModelTooLargeError):
        fc.load(fc.urdf_string(fc.FlexibleLink(paper_beam, segments=400)), max_memory=2**30)


# The peak resident size of this process image, VmHWM. Not getrusage's ru_maxrss: Linux keeps
# that across exec, so a child of a large pytest process would start at pytest's peak.
MEASURE = """
import sys
import pinocchio as pin
import flexchain as fc

def peak():
    with open("/proc/self/status") as fh:
        return next(int(line.split()[1]) * 1024 for line in fh if line.startswith("VmHWM:"))

beam = fc.Beam.rectangular(0.5, 0.08, 0.001, 200e9, 7850.0)
model = pin.buildModelFromXML(fc.urdf_string(fc.FlexibleLink(beam, segments=int(sys.argv[1]))))
before = peak()
data = model.createData()
print(peak() - before)
"""


@pytest.mark.slow
def test_memory_estimate_matches_measurement() -> None:
    # The estimate must cover the real peak of building Data, and not overstate it much.
    nv = 200
    out = subprocess.run([sys.executable, "-c", MEASURE, str(nv)], capture_output=True,
                         text=True, timeout=120, check=True)
    measured = int(out.stdout.split()[-1])
    assert measured <= fc.chain.memory.data_bytes(nv) <= 1.5 * measured
    assert fc.chain.memory.max_dofs(fc.chain.memory.data_bytes(123)) == 123


# -- flexchain metadata and paths read back ----------------------------------------------------


BEAM = fc.Beam.rectangular(0.3, 0.02, 0.002, 200e9, 7850.0)


def _hub_urdf() -> str:
    text = fc.urdf_string(fc.FlexibleLink(BEAM, segments=3, hub=fc.Hub(2e-3, "y", 0.01)))
    assert '<hub inertia="0.002" axis="y" damping="0.01"/>' in text
    return text


def test_hub_metadata_without_damping_reads_as_no_damping() -> None:
    text = _hub_urdf().replace(' damping="0.01"/>', "/>")
    hub = fc.read_urdf(text).links[0].hub
    assert (hub.inertia, hub.axis, hub.damping) == (2e-3, "y", 0.0)


def test_hub_metadata_without_inertia_is_refused_naming_it() -> None:
    text = _hub_urdf().replace('<hub inertia="0.002" ', "<hub ")
    with pytest.raises(fc.errors.URDFError, match=r"hub\.inertia"):
        fc.read_urdf(text)


def test_stepped_beam_metadata_reads_back_piece_by_piece() -> None:
    steel = fc.Beam.rectangular(0.2, 0.03, 0.004, 200e9, 7850.0)
    alu = fc.Beam.rectangular(0.4, 0.02, 0.002, 70e9, 2700.0)
    link = fc.read_urdf(fc.urdf_string(fc.FlexibleLink(fc.SteppedBeam((steel, alu)),
                                                       segments=6))).links[0]
    assert isinstance(link.beam, fc.SteppedBeam)
    got = [(b.length, b.youngs_modulus, b.density, b.section.width, b.section.thickness)
           for b in link.beam.pieces]
    assert got == [(0.2, 200e9, 7850.0, 0.03, 0.004), (0.4, 70e9, 2700.0, 0.02, 0.002)]


def test_path_errors_name_the_path(tmp_path) -> None:
    with pytest.raises(fc.errors.URDFError, match="is a directory") as exc:
        fc.load(tmp_path)
    assert repr(str(tmp_path)) in str(exc.value)
    missing = tmp_path / "nope.urdf"
    with pytest.raises(fc.errors.URDFError, match="not found") as exc:
        fc.load(missing)
    assert repr(str(missing)) in str(exc.value)


def _tapered_urdf() -> str:
    beam = fc.TaperedBeam(0.8, fc.Rectangular(0.04, 0.006), fc.Rectangular(0.02, 0.002),
                          200e9, 7850.0, 80e9)
    return fc.urdf_string(fc.FlexibleLink(beam, segments=4))


def test_tapered_beam_metadata_reads_back_its_two_ends() -> None:
    beam = fc.read_urdf(_tapered_urdf()).links[0].beam
    assert isinstance(beam, fc.TaperedBeam)
    assert (beam.length, beam.youngs_modulus, beam.density, beam.shear_modulus) == (
        0.8, 200e9, 7850.0, 80e9)
    assert (beam.root.width, beam.root.thickness) == (0.04, 0.006)
    assert (beam.tip.width, beam.tip.thickness) == (0.02, 0.002)


@pytest.mark.parametrize("end", ["root", "tip"])
def test_tapered_beam_metadata_without_an_end_is_refused_naming_it(end: str) -> None:
    text = _tapered_urdf()
    start = text.index(f"<{end} ")
    stop = text.index("/>", start) + 2
    with pytest.raises(fc.errors.URDFError, match=f"^invalid flexchain metadata: <tapered_beam> "
                                           f"metadata without a <{end}> element$"):
        fc.read_urdf(text[:start] + text[stop:])


def test_flexible_link_metadata_without_a_beam_is_refused_naming_it() -> None:
    text = _hub_urdf()
    start = text.index("<beam ")
    stop = text.index("/>", start) + 2
    with pytest.raises(fc.errors.URDFError, match="^invalid flexchain metadata: <flexible_link> "
                                           "metadata without a <beam> element$"):
        fc.read_urdf(text[:start] + text[stop:])


def test_spatial_axial_link_reads_back_spatial_and_axial() -> None:
    link = fc.FlexibleLink(BEAM, segments=3, bending="spatial", axial=True)
    back = fc.read_urdf(fc.urdf_string(link)).links[0]
    assert (back.bending, back.axial) == ("spatial", True)
    planar = fc.read_urdf(fc.urdf_string(fc.FlexibleLink(BEAM, segments=3))).links[0]
    assert (planar.bending, planar.axial) == ("planar", False)


def test_metadata_without_its_optional_attributes_reads_the_documented_defaults() -> None:
    # A hand-edited <flexible_link> with only the beam, segments and layout: no tip mass, no
    # name prefix, the vertical plane, planar bending, no axial stretch (FlexibleLink's defaults).
    text = fc.urdf_string(fc.FlexibleLink(BEAM, segments=3))
    full = ('<flexible_link name_prefix="" segments="3" layout="hencky" plane="vertical" '
            'tip_mass="0.0">')
    assert full in text
    link = fc.read_urdf(text.replace(full, '<flexible_link segments="3" layout="hencky">')).links[0]
    assert (link.tip_mass, link.name_prefix, link.plane, link.bending, link.axial) == (
        0.0, "", "vertical", "planar", False)
    assert (link.segments, link.layout) == (3, "hencky")


# -- refusals: the inertia, the metadata against the springs, numbers, encoding ------------
def _hand() -> str:
    from test_off_defaults import _hand_urdf          # three pieces written out by hand
    return _hand_urdf()


def test_inertia_that_is_not_positive_semi_definite_is_refused_with_its_values() -> None:
    # ixx = 1e-9, iyy = izz ≈ 4.2e-5 and ixy = 1: eigenvalues ≈ −1, 4.2e-5, +1 (one negative)
    text = _hand()
    i = text.index('<link name="p2">')
    bad = text[:i] + text[i:].replace('ixy="0"', 'ixy="1.0"', 1)
    with pytest.raises(fc.errors.URDFError) as exc:
        fc.read_urdf(bad)
    msg = str(exc.value)
    assert msg.startswith("inertia of link 'p2' (ixx=1e-09, iyy=")
    assert "ixy=1.0, ixz=0.0, iyz=0.0 kg·m²) is not positive semi-definite" in msg
    # the x-y block [[a, 1], [1, b]] has the eigenvalue (a + b)/2 − √(((a − b)/2)² + 1)
    a, b = 1e-9, 0.05 * 0.1**2 / 12
    smallest = (a + b) / 2 - math.sqrt(((a - b) / 2) ** 2 + 1.0)
    assert msg.endswith(f"smallest eigenvalue {smallest:.6g} kg·m²")


def test_inertia_entry_that_is_not_a_number_is_named() -> None:
    with pytest.raises(fc.errors.URDFError, match=r"^inertia ixz of link 'p1' = 'x' is not a number$"):
        fc.read_urdf(_hand().replace('ixz="0"', 'ixz="x"', 1))


def test_inertia_without_products_reads_them_as_zero() -> None:
    # Only the diagonal given (URDF readers take missing entries as 0): a valid diagonal inertia.
    text = _hand().replace(' ixy="0" ixz="0" iyz="0"', "")
    assert 'ixy="' not in text
    assert fc.read_urdf(text).masses["p1"] == pytest.approx(0.05)
    # ... and a link with a mass but no <inertia> at all is read too
    i = text.index('<link name="p2">')
    j = text.index("/>", text.index("<inertia ", i)) + 2
    no_inertia = text[:text.index("<inertia ", i)] + text[j:]
    assert fc.read_urdf(no_inertia).masses["p2"] == pytest.approx(0.05)


def _three() -> str:
    return fc.urdf_string(fc.FlexibleLink(BEAM, segments=3))


def test_spring_disagreeing_with_the_metadata_is_refused() -> None:
    text = _three()
    value = re.search(r"<springStiffness>([^<]*)</springStiffness>", text).group(1)
    k = float(value)
    assert k == pytest.approx(200e9 * 0.02 * 0.002**3 / 12 / 0.1, rel=1e-14)   # E·I/l
    old = f"<springStiffness>{value}</springStiffness>"
    assert text.count(old) == 3
    doubled = text.replace(old, f"<springStiffness>{2 * k!r}</springStiffness>", 1)
    with pytest.raises(fc.errors.URDFError, match=r"springStiffness of joint 'j1' = .* disagrees with "
                                           r"the flexchain metadata .*; fix or remove the "
                                           r"<flexchain> element$"):
        fc.read_urdf(doubled)
    start = text.index('<gazebo reference="j3">')
    missing = text[:start] + text[text.index("</gazebo>", start) + len("</gazebo>"):]
    with pytest.raises(fc.errors.URDFError, match=r"^flexchain metadata segments = 3 describes 3 springs, "
                                           r"the file has 2 springs; fix or remove the "
                                           r"<flexchain> element$"):
        fc.read_urdf(missing)
    renamed = text.replace('"j3"', '"jx"')
    with pytest.raises(fc.errors.URDFError, match=r"^flexchain metadata \(segments = 3\) names joint "
                                           r"'j3', which has no spring in the file; fix or remove "
                                           r"the <flexchain> element$"):
        fc.read_urdf(renamed)
    bad_meta = text.replace('segments="3" layout="hencky"', 'segments="3" layout="nope"')
    with pytest.raises(fc.errors.URDFError, match=r"^invalid flexchain metadata: .*layout"):
        fc.read_urdf(bad_meta)


def test_arm_metadata_reads_back_and_is_checked_against_the_springs() -> None:
    arm = fc.Arm((fc.DrivenJoint("shoulder", "y", rotor_inertia=2e-5, gear_ratio=50.0),
                  fc.RigidLink("upper", 0.3, 1.2, radius=0.02), fc.DrivenJoint("elbow", "y"),
                  fc.FlexibleLink(BEAM, segments=3, name_prefix="fore_")), payload_mass=0.1)
    text = fc.urdf_string(arm)
    info = fc.read_urdf(text)
    assert info.arm == arm
    assert info.armature == {"shoulder": 50.0**2 * 2e-5, "elbow": 0.0}
    assert set(info.stiffness) == {"fore_j1", "fore_j2", "fore_j3"}
    start = text.index('<gazebo reference="fore_j3">')
    missing = text[:start] + text[text.index("</gazebo>", start) + len("</gazebo>"):]
    with pytest.raises(fc.errors.URDFError, match="describes 3 springs, the file has 2 springs"):
        fc.read_urdf(missing)


def test_numbers_missing_or_not_finite_are_named() -> None:
    text = _hand()
    with pytest.raises(fc.errors.URDFError, match=r"^springStiffness of joint 'j2' is missing$"):
        fc.read_urdf(text.replace("<springStiffness>25.0</springStiffness>",
                                  "<springStiffness></springStiffness>"))
    with pytest.raises(fc.errors.URDFError,
                       match=r"^springStiffness of joint 'j2' = 'inf' is not finite$"):
        fc.read_urdf(text.replace("<springStiffness>25.0</springStiffness>",
                                  "<springStiffness>inf</springStiffness>"))


def test_dtd_and_encoding_refusals_say_what_is_wrong(tmp_path) -> None:
    with pytest.raises(fc.errors.URDFError) as exc:
        fc.read_urdf('<?xml version="1.0"?><!DOCTYPE robot [<!ENTITY a "b">]><robot name="x"/>')
    assert str(exc.value) == ("the URDF contains a DTD or an entity declaration (<!DOCTYPE / "
                              "<!ENTITY); flexchain refuses them, as they can expand without "
                              "bound or read local files")
    with pytest.raises(fc.errors.URDFError, match=r"^malformed URDF XML: .*line 1"):
        fc.read_urdf('<robot name="x"><link name="a"></robot>')
    path = tmp_path / "latin1.urdf"
    # declared Latin-1, so the XML parser accepts it; flexchain reads UTF-8 only
    latin = '<?xml version="1.0" encoding="ISO-8859-1"?>' + _hand().replace('name="hand"',
                                                                           'name="h\xe9"')
    path.write_bytes(latin.encode("latin-1"))
    with pytest.raises(fc.errors.URDFError, match="is not UTF-8 text") as exc:
        fc.read_urdf(path)
    assert str(exc.value).startswith(repr(str(path)))


def test_xml_text_with_leading_whitespace_is_read_as_xml() -> None:
    assert fc.read_urdf("\n   " + _hand()).movable_joints == ("j1", "j2", "j3")


# -- counting joints while streaming, and the memory refusal at its boundary ---------------
def test_movable_joints_counted_from_text_bytes_and_path(tmp_path) -> None:
    text = _hand()                                   # three revolute joints and one fixed one
    path = tmp_path / "hand.urdf"
    path.write_text(text)
    for source in (text, "\n  " + text, text.encode("utf-8"), path, str(path)):
        assert fc.io.urdf_read.count_movable_joints(source) == 3
    assert fc.io.urdf_read.count_movable_joints(text, stop_after=1) == 2    # stops after the 2nd


@pytest.mark.parametrize("as_file", [False, True])
def test_memory_refusal_at_its_boundary(tmp_path, as_file: bool) -> None:
    from flexchain.chain.memory import data_bytes

    source = _hand()
    if as_file:
        source = tmp_path / "hand.urdf"
        source.write_text(_hand())
    assert fc.read_urdf(source, max_memory=data_bytes(3)).movable_joints == ("j1", "j2", "j3")
    with pytest.raises(fc.errors.ModelTooLargeError) as exc:
        fc.read_urdf(source, max_memory=data_bytes(3) - 1)
    err = exc.value
    assert (err.nv, err.required_bytes, err.available_bytes, err.limit, err.at_least) == (
        3, data_bytes(3), data_bytes(3) - 1, "max_memory", True)


# -- springs, dampers and joints of a hand-written URDF -------------------------------------------
def test_gazebo_elements_without_a_spring_are_skipped() -> None:
    # A <gazebo> that gives a link a material (no spring) before the springs, and one without a
    # reference: neither stops nor breaks the reading of the springs after them.
    extra = ('<gazebo reference="p1"><material>Gazebo/Blue</material></gazebo>'
             '<gazebo><static>false</static></gazebo>')
    text = _hand().replace("<gazebo ", extra + "<gazebo ", 1)
    info = fc.read_urdf(text)
    assert info.stiffness == {"j1": 40.0, "j2": 25.0, "j3": 10.0}


def test_missing_spring_reference_and_dynamics_read_as_zero() -> None:
    text = re.sub(r"<springReference>[^<]*</springReference>", "", _hand())
    text = re.sub(r'<dynamics damping="[^"]*"/>', "", text)
    info = fc.read_urdf(text)
    assert info.reference == {"j1": 0.0, "j2": 0.0, "j3": 0.0}
    assert info.damping == {"j1": 0.0, "j2": 0.0, "j3": 0.0}


def test_zero_stiffness_is_a_free_hinge_and_negative_values_are_refused() -> None:
    text = _hand()
    assert fc.read_urdf(text.replace("<springStiffness>25.0<", "<springStiffness>0.0<")
                        ).stiffness["j2"] == 0.0
    with pytest.raises(fc.errors.URDFError, match=r"^springStiffness of joint 'j2' = -25.0 is negative; "
                                           r"expected >= 0$"):
        fc.read_urdf(text.replace("<springStiffness>25.0<", "<springStiffness>-25.0<"))
    with pytest.raises(fc.errors.URDFError, match=r"^joint 'j2' damping = -0.02 is negative$"):
        fc.read_urdf(text.replace('damping="0.02"', 'damping="-0.02"'))
    with pytest.raises(fc.errors.URDFError, match=r"^joint 'j2' damping = 'x' is not a number$"):
        fc.read_urdf(text.replace('damping="0.02"', 'damping="x"'))
    with pytest.raises(fc.errors.URDFError,
                       match=r"^springReference of joint 'j2' = 'x' is not a number$"):
        fc.read_urdf(text.replace("<springReference>-0.05<", "<springReference>x<"))


def test_two_springs_on_one_joint_and_unsupported_joints_are_refused_by_name() -> None:
    text = _hand()
    twice = text.replace('<gazebo reference="j1">', '<gazebo reference="j2"><springStiffness>1.0'
                         '</springStiffness></gazebo><gazebo reference="j1">', 1)
    with pytest.raises(fc.errors.URDFError, match=r"^joint 'j2' has two <gazebo><springStiffness> "
                                           r"entries; give each joint one spring$"):
        fc.read_urdf(twice)
    with pytest.raises(fc.errors.URDFError, match=r"^<gazebo reference='p1'> gives a spring to a joint "
                                           r"that is not a revolute or prismatic joint of this "
                                           r"URDF$"):
        fc.read_urdf(text.replace('<gazebo reference="j1">', '<gazebo reference="p1">'))
    with pytest.raises(fc.errors.URDFError, match=r"^joint 'j2' has type 'continuous'; flexchain models "
                                           r"support revolute, prismatic and fixed joints; "
                                           r"flexchain.attach and flexchain.splice write "
                                           r"continuous joints as revolute joints without a "
                                           r"bound$"):
        fc.read_urdf(text.replace('name="j2" type="revolute"', 'name="j2" type="continuous"'))
    with pytest.raises(fc.errors.URDFError, match=r"^the URDF has no flexchain springs: no joint has a "
                                           r"<gazebo reference=\"JOINT\"><springStiffness> "
                                           r"element \(is this a flexchain URDF\?\)$"):
        fc.read_urdf(re.sub(r"<gazebo .*?</gazebo>", "", text))


def test_an_arm_without_flexible_links_has_no_springs_and_loads() -> None:
    arm = fc.Arm((fc.DrivenJoint("shoulder", "y"), fc.RigidLink("upper", 0.3, 1.2, radius=0.02)))
    info = fc.read_urdf(fc.urdf_string(arm))
    assert info.stiffness == {} and info.arm == arm
    assert info.movable_joints == ("shoulder",)


def test_arm_metadata_reads_back_every_non_default_value() -> None:
    arm = fc.Arm((fc.DrivenJoint("shoulder", "y", lower=-1.2, upper=0.8, effort=30.0,
                                 velocity=2.5, rotor_inertia=3e-5, gear_ratio=80.0, damping=0.04),
                  fc.RigidLink("upper", 0.3, 1.2, radius=0.03, com=(0.12, 0.0, 0.01),
                               inertia=(1e-3, 9e-3, 9.5e-3, 0.0, 1e-5, 0.0)),
                  fc.DrivenJoint("elbow", (0.0, 0.6, 0.8)),
                  fc.FlexibleLink(BEAM, segments=3, name_prefix="fore_")),
                 payload_mass=0.25, payload_inertia=(2e-4, 2e-4, 3e-4, 0.0, 0.0, 1e-6),
                 name="my_arm", name_prefix="r1_")
    back = fc.read_urdf(fc.urdf_string(arm)).arm
    assert back == arm
    shoulder, upper, elbow = back.parts[:3]
    assert (shoulder.lower, shoulder.upper, shoulder.effort, shoulder.velocity,
            shoulder.damping) == (-1.2, 0.8, 30.0, 2.5, 0.04)
    assert (upper.radius, upper.com, upper.inertia) == (0.03, (0.12, 0.0, 0.01),
                                                        (1e-3, 9e-3, 9.5e-3, 0.0, 1e-5, 0.0))
    assert tuple(elbow.axis) == pytest.approx((0.0, 0.6, 0.8))
    assert (back.payload_mass, back.payload_inertia, back.name, back.name_prefix) == (
        0.25, (2e-4, 2e-4, 3e-4, 0.0, 0.0, 1e-6), "my_arm", "r1_")


def test_arm_metadata_without_its_optional_attributes_reads_the_defaults() -> None:
    arm = fc.Arm((fc.DrivenJoint("shoulder", "y"), fc.RigidLink("upper", 0.3, 1.2),
                  fc.DrivenJoint("elbow", "y"), fc.FlexibleLink(BEAM, segments=3)))
    text = fc.urdf_string(arm)
    head = '<arm name="flexchain_arm" name_prefix="" payload_mass="0.0">'
    assert head in text and '<flexible name_prefix=""/>' in text
    text = text.replace(head, "<arm>").replace('<flexible name_prefix=""/>', "<flexible/>")
    back = fc.read_urdf(text).arm
    assert back == arm
    assert (back.name, back.name_prefix, back.payload_mass, back.payload_inertia) == (
        "flexchain_arm", "", 0.0, None)


def test_version_and_link_masses_are_read_and_checked() -> None:
    assert fc.read_urdf(_three()).version == fc.__version__
    assert fc.read_urdf(_hand()).version is None                 # no <flexchain> element
    text = _hand()
    with pytest.raises(fc.errors.URDFError, match=r"^mass of link 'p1' = 'x' is not a number$"):
        fc.read_urdf(text.replace('<mass value="0.05"/>', '<mass value="x"/>', 1))
    with pytest.raises(fc.errors.URDFError, match=r"^mass of link 'p1' = -0.05 kg is negative; "
                                           r"expected >= 0$"):
        fc.read_urdf(text.replace('<mass value="0.05"/>', '<mass value="-0.05"/>', 1))
