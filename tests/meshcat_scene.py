"""Reading the meshcat commands a Viewer sent (a recording server's list of dicts), and the
strip the viewer tests draw (the seed paper's 500 × 80 × 1 mm steel)."""

from __future__ import annotations

import base64
import gzip
import json
import re

import numpy as np

import flexchain as fc

E, RHO, L, WIDTH, THICK = 200e9, 7850.0, 0.5, 0.08, 0.001     # Pa, kg/m³, m


def html_commands(html: str) -> list[dict]:
    """The msgpack drawing commands of a static HTML page, each shared mesh file (the page's
    gzip-compressed asset table, ``const assets = [[kind, base64], ...]``) put back in place:
    text as str, bytes as bytes, a typed array as a msgpack Ext of its code."""
    import umsgpack

    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)
    table = re.search(r"const assets = (\[.*?\]);\n", html)
    assets = []
    for kind, data in (json.loads(table.group(1)) if table else []):
        raw = gzip.decompress(base64.b64decode(data))
        assets.append(raw.decode() if kind == "text" else raw if kind == "bytes"
                      else umsgpack.Ext(kind, raw))

    def restore(node: object) -> object:
        if isinstance(node, dict):
            if list(node) == ["flexchain_asset"]:
                return assets[node["flexchain_asset"]]
            return {k: restore(v) for k, v in node.items()}
        if isinstance(node, list):
            return [restore(v) for v in node]
        return node

    return [restore(umsgpack.unpackb(base64.b64decode(b))) for b in blobs]  # type: ignore[misc]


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
