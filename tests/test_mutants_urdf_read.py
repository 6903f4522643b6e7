"""Reading flexchain metadata and paths: the cases mutation testing of ``urdf_read`` found open.

Each test reads a file whose content is known by construction (a spec written with explicit
numbers, then an attribute removed or a part changed by hand) and checks what comes back
against those numbers, or the refusal against the named field.
"""

from __future__ import annotations

import pytest

import flexchain as fc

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
    with pytest.raises(fc.URDFError, match=r"hub\.inertia"):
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
    with pytest.raises(fc.URDFError, match="is a directory") as exc:
        fc.load(tmp_path)
    assert repr(str(tmp_path)) in str(exc.value)
    missing = tmp_path / "nope.urdf"
    with pytest.raises(fc.URDFError, match="not found") as exc:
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
    with pytest.raises(fc.URDFError, match=f"<tapered_beam> metadata without a <{end}> element"):
        fc.read_urdf(text[:start] + text[stop:])


def test_flexible_link_metadata_without_a_beam_is_refused_naming_it() -> None:
    text = _hub_urdf()
    start = text.index("<beam ")
    stop = text.index("/>", start) + 2
    with pytest.raises(fc.URDFError, match="<flexible_link> metadata without a <beam> element"):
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
    full = '<flexible_link name_prefix="" segments="3" layout="hencky" plane="vertical" tip_mass="0.0">'
    assert full in text
    link = fc.read_urdf(text.replace(full, '<flexible_link segments="3" layout="hencky">')).links[0]
    assert (link.tip_mass, link.name_prefix, link.plane, link.bending, link.axial) == (
        0.0, "", "vertical", "planar", False)
    assert (link.segments, link.layout) == (3, "hencky")
