"""Loading refuses bad, hostile and oversized URDFs with clear errors, quickly."""

from __future__ import annotations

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
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    start = time.perf_counter()
    with pytest.raises(fc.URDFError, match="DTD|entity"):
        fc.load(BILLION_LAUGHS)
    assert time.perf_counter() - start < 1.0
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before < 50_000  # KiB


def test_external_entity_does_not_leak_file(tmp_path: Path) -> None:
    secret = tmp_path / "secret.txt"
    secret.write_text("TOP-SECRET-12345")
    with pytest.raises(fc.URDFError) as info:
        fc.load(_xxe(secret))
    assert "TOP-SECRET" not in str(info.value)
    path = tmp_path / "x.urdf"
    path.write_text(_xxe(secret))
    with pytest.raises(fc.URDFError) as info:
        fc.read_urdf(path)
    assert "TOP-SECRET" not in str(info.value)


def test_malformed_xml() -> None:
    with pytest.raises(fc.URDFError, match="malformed"):
        fc.load("<robot name='x'><link name='a'></robot>")


def test_not_a_robot() -> None:
    with pytest.raises(fc.URDFError, match="root element"):
        fc.load("<sdf version='1.6'/>")


def test_urdf_without_springs(paper_beam: fc.Beam) -> None:
    text = fc.urdf_string(fc.FlexibleLink(paper_beam, segments=3))
    start = text.index("  <gazebo")
    stripped = text[:start] + text[text.index("</robot>"):]
    with pytest.raises(fc.URDFError, match="no flexchain springs"):
        fc.load(stripped)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(fc.URDFError, match="not found") as info:
        fc.load(tmp_path / "nope.urdf")
    assert isinstance(info.value, FileNotFoundError)


def test_negative_stiffness_in_file(paper_beam: fc.Beam) -> None:
    text = fc.urdf_string(fc.FlexibleLink(paper_beam, segments=2))
    k = repr(paper_beam.EI / 0.25)
    with pytest.raises(fc.URDFError, match="negative"):
        fc.load(text.replace(f"<springStiffness>{k}", f"<springStiffness>-{k}", 1))
    with pytest.raises(fc.URDFError, match="not a number"):
        fc.load(text.replace(f"<springStiffness>{k}", "<springStiffness>stiff", 1))


def test_spring_on_unknown_joint(paper_beam: fc.Beam) -> None:
    text = fc.urdf_string(fc.FlexibleLink(paper_beam, segments=2))
    with pytest.raises(fc.URDFError, match="not a revolute"):
        fc.load(text.replace('<gazebo reference="j2">', '<gazebo reference="j99">'))


def test_continuous_joint_refused(paper_beam: fc.Beam) -> None:
    text = fc.urdf_string(fc.FlexibleLink(paper_beam, segments=2))
    with pytest.raises(fc.URDFError, match="continuous"):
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
    with pytest.raises(fc.ModelTooLargeError) as info:
        fc.build(link)
    assert time.perf_counter() - start < 2.0
    message = str(info.value)
    assert "nv = 3000" in message and "GiB" in message and "#2949" in message
    assert info.value.required_bytes == fc.data_bytes(3000)
    # the same check guards load() of a file
    with pytest.raises(fc.ModelTooLargeError):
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


def test_memory_estimate_matches_measurement() -> None:
    # The estimate must cover the real peak of building Data, and not overstate it much.
    nv = 200
    out = subprocess.run([sys.executable, "-c", MEASURE, str(nv)], capture_output=True,
                         text=True, timeout=120, check=True)
    measured = int(out.stdout.split()[-1])
    assert measured <= fc.data_bytes(nv) <= 1.5 * measured
    assert fc.chain.memory.max_dofs(fc.data_bytes(123)) == 123
