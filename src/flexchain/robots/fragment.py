"""The flexible part to mount: a prefixed chain, its URDF fragment, its bodies along the beam.

Anything that renders a flexchain URDF fragment can be mounted (a FlexibleLink, an Arm, a
Chain, an object with ``to_chain()``); lengths in m, masses in kg.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
from lxml import etree

from flexchain.chain import discretize
from flexchain.chain.chain import Chain
from flexchain.description.arm import Arm
from flexchain.description.link import FlexibleLink
from flexchain.errors import SpecError
from flexchain.io.urdf_read import parse_xml
from flexchain.io.urdf_write import fragment_urdf

__all__ = ["DEFAULT_PREFIX", "prefixed", "as_chain", "chain_root", "root_to_tip", "fragment_xml",
           "chain_masses", "chain_pieces", "host_body", "elastic_names"]

#: Prefix given to a mounted link whose own ``name_prefix`` is empty.
DEFAULT_PREFIX = "flex_"


def prefixed(item: Any, prefix: str | None) -> tuple[Any, str]:
    """The item with its name prefix set (``DEFAULT_PREFIX`` when it has none)."""
    if isinstance(item, Chain):
        if prefix is not None:
            raise SpecError("prefix", prefix, "None for a Chain (its names are already set)")
        return item, ""
    if isinstance(item, Arm):
        chosen = DEFAULT_PREFIX if prefix is None else prefix
        if not chosen:
            raise SpecError("prefix", chosen, "a non-empty prefix for names added to a robot")
        return item.with_prefix(chosen), chosen
    own = getattr(item, "name_prefix", None)
    if own is None:
        raise SpecError("flexible_link", type(item).__name__,
                        "a FlexibleLink, a Chain or an object with name_prefix and to_chain()")
    chosen = prefix if prefix is not None else (own or DEFAULT_PREFIX)
    if not chosen:
        raise SpecError("prefix", chosen, "a non-empty prefix for names added to a robot")
    if chosen != own:
        item = dataclasses.replace(item, name_prefix=chosen)
    return item, chosen


def as_chain(item: Any) -> Chain:
    """The :class:`Chain` of a FlexibleLink, an Arm, a Chain or a ``to_chain()`` object."""
    if isinstance(item, Chain):
        return item
    if isinstance(item, (FlexibleLink, Arm)):
        return discretize(item)
    to_chain = getattr(item, "to_chain", None)
    if callable(to_chain):
        chain = to_chain()
        if isinstance(chain, Chain):
            return chain
    raise SpecError("flexible_link", type(item).__name__,
                    "a FlexibleLink, a Chain or an object whose to_chain() returns a Chain")


def chain_root(chain: Chain) -> str:
    """Name of the chain's one root body (the clamp side)."""
    children = {j.child for j in chain.joints}
    roots = [b.name for b in chain.bodies if b.name not in children]
    if len(roots) != 1:
        raise SpecError("chain", roots, "a chain with exactly one root body")
    return roots[0]


def root_to_tip(chain: Chain) -> np.ndarray:
    """Translation from the chain's root to its tip frame at the reference shape, m.

    Generated chains place every joint with a translation only (rpy 0), and the reference shape
    is q = 0 for generated links.
    """
    by_child = {j.child: j for j in chain.joints}
    offset = np.zeros(3)
    body = chain.tip_frame
    while body in by_child:
        joint = by_child[body]
        if joint.reference != 0.0:
            raise SpecError(f"reference of joint {joint.name!r}", joint.reference,
                            "0 for a spliced link (the downstream robot is placed at q = 0)")
        offset += np.asarray(joint.origin, dtype=float)
        body = joint.parent
    return offset


def fragment_xml(chain: Chain, carriers: tuple[str, ...] = ()) -> etree._Element:
    """The chain's URDF, parsed: the elements to insert into a robot. Its massless bodies, and
    those of ``carriers`` (that the robot's joints will hang on), get Gazebo's point masses."""
    return parse_xml(fragment_urdf(chain, carriers))


def chain_masses(chain: Chain) -> tuple[float, float]:
    """(mass on the beam pieces, mass at the tip), kg."""
    tip = math.fsum(b.mass for b in chain.bodies if b.name == chain.tip_frame)
    pieces = math.fsum(b.mass for b in chain.bodies if b.length > 0.0)
    return pieces, tip


def chain_pieces(chain: Chain) -> list[tuple[str, float, float, np.ndarray]]:
    """(name, start, length, frame origin) of every rigid piece of the chain, root to tip, at
    the reference shape; start is the arc length (m) of the piece's frame from the root."""
    by_child = {j.child: j for j in chain.joints}
    out = []
    for body in chain.bodies:
        if body.length <= 0.0:
            continue
        origin, name = np.zeros(3), body.name
        while name in by_child:
            origin = origin + np.asarray(by_child[name].origin, dtype=float)
            name = by_child[name].parent
        out.append((body.name, float(origin[0]), body.length, origin))
    return out


def host_body(pieces: list[tuple[str, float, float, np.ndarray]], chain: Chain, s: float,
          length: float) -> tuple[str | None, np.ndarray]:
    """The body a child joint at arc length ``s`` (m) along the link hangs on, and its frame's
    origin in the beam's axes: the rigid piece whose span holds s (the downstream one at a
    node), the tip frame for s at or beyond the link's end, None (the link itself) behind the
    clamp."""
    if s >= length * (1.0 - 1e-12):
        return chain.tip_frame, root_to_tip(chain)
    if s <= 0.0:
        return None, np.zeros(3)
    for name, start, _, origin in reversed(pieces):
        if s >= start * (1.0 - 1e-12):
            return name, origin
    name, _, _, origin = pieces[0]      # pragma: no cover - the first piece starts at the root
    return name, origin


def elastic_names(chain: Chain) -> tuple[str, ...]:
    """Names of the chain's elastic joints, in order."""
    return tuple(j.name for j in chain.elastic_joints)
