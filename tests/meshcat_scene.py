"""Reading the meshcat commands a Viewer sent (a recording server's list of dicts), and the
strip the viewer tests draw (the seed paper's 500 × 80 × 1 mm steel)."""

from __future__ import annotations

import numpy as np

import flexchain as fc

E, RHO, L, WIDTH, THICK = 200e9, 7850.0, 0.5, 0.08, 0.001     # Pa, kg/m³, m


def scene_objects(cmds: list[dict]) -> dict[str, dict]:
    """The set_object commands by path."""
    return {c["path"]: c for c in cmds if c["type"] == "set_object"}


def scene_transforms(cmds: list[dict]) -> dict[str, np.ndarray]:
    """The set_transform commands by path, as 4×4 matrices (meshcat sends them column-major)."""
    return {c["path"]: np.array(c["matrix"], dtype=float).reshape(4, 4).T
            for c in cmds if c["type"] == "set_transform"}


def scene_properties(cmds: list[dict]) -> dict[tuple[str, str], object]:
    """The set_property commands by (path, property)."""
    return {(c["path"], c["property"]): c["value"] for c in cmds if c["type"] == "set_property"}


def colour_bytes(color: int) -> np.ndarray:
    """The (r, g, b) bytes of a 0xRRGGBB colour."""
    return np.array([(color >> 16) & 0xFF, (color >> 8) & 0xFF, color & 0xFF])


def strip_beam() -> fc.Beam:
    return fc.Beam.rectangular(L, WIDTH, THICK, E, RHO)
