"""Give every massless link a mass for Gazebo, without changing the dynamics.

SDFormat's URDF converter (what Gazebo uses to load a URDF, ``ign sdf -p``) silently drops a
link whose mass is zero (to libsdformat's tolerance, 1e-6 kg) after it has merged the links
welded by fixed joints, together with everything below it; and SDFormat itself gives a link
without ``<inertial>`` 1 kg. flexchain's chains have such links: the world-fixed root when the
clamp piece is empty (uniform layout) or a driven joint sits at the base, a hub link on a
uniform link, the two intermediate bodies ``j*_a``, ``j*_b`` of a spatial node (three joints
share one point) and ``j*_c`` with ``axial``, a motor output link followed directly by another
joint.

The fix moves a point mass δ from the nearest massive body D to the massless link L, placed at
a point P fixed on both: P lies on the axis of every joint between L and D (all revolute), so
it does not move relative to either in any configuration. A particle at a point common to two
bodies contributes the same spatial inertia to the system whichever of the two carries it, so
M(q), the gravity torques, RNEA and ABA are unchanged (to rounding); D keeps m − δ with its
centre of mass and inertia corrected (parallel-axis theorem) so that D + δ at P is exactly the
original D. The total mass is unchanged.

* P is first looked for downwards: the origin of L's child joint, through every joint down to
  the first massive body (a spatial node's point; a hub's joint origin, on its axis). Failing
  that, upwards: L's own frame origin (its parent joint's origin), up to the first massive
  ancestor (a spatial node with ``axial``, whose last joint is prismatic).
* A massless body welded by a fixed joint to a massive one, with a movable joint below it (an
  arm's link ``tip`` carrying the next motor), is dropped by libsdformat 12 too (measured): it
  gets δ from the heaviest body of its rigid group, at its own origin; so does a body named in
  ``carriers``, on which a robot's joints will hang (:func:`flexchain.splice`).
* δ = max(:data:`MASS_FRACTION` × m_D, :data:`MIN_POINT_MASS`) for each move (a body gives one
  δ per massless link it serves), so Gazebo's solvers see mass ratios ~100, not 1e12.
* D's remaining inertia must be physically valid (its second moment Σ = ½ tr(I)·1 − I positive
  semi-definite, i.e. the inertia positive and the triangle inequalities hold); where it is not,
  or where no common point exists, :class:`ExportError` is raised: no tiny mass is invented.
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass, replace

import numpy as np

from flexchain.chain.chain import Body, Chain, Joint
from flexchain.chain.tree import Tree, chain_tree, inertia_matrix, lump_fixed
from flexchain.errors import ExportError

__all__ = ["PointMass", "gazebo_tree", "gazebo_chain", "MASS_FRACTION", "MIN_POINT_MASS",
           "SDFORMAT_MIN_MASS"]

#: Fraction of the donor body's mass moved to each massless link.
MASS_FRACTION = 0.01
#: Smallest point mass moved, kg (twice libsdformat's zero-mass tolerance).
MIN_POINT_MASS = 2e-6
#: libsdformat drops a link whose merged mass is within this of zero, kg (measured with
#: libsdformat 12.3: 5e-7 kg is dropped, 2e-6 kg kept; its ``equal(mass, 0.0)`` tolerance).
SDFORMAT_MIN_MASS = 1e-6


@dataclass(frozen=True)
class PointMass:
    """A point mass ``mass`` (kg) moved from body ``source`` to body ``target``.

    ``at`` is the point in the frame of ``target`` (m); the same point in ``source``'s frame at
    q = 0 is ``at_source``.
    """

    source: str
    target: str
    mass: float
    at: tuple[float, float, float]
    at_source: tuple[float, float, float]


class _State:
    """Mass (kg), world centre of mass (m) and world inertia about it (kg·m²) at q = 0."""

    def __init__(self, mass: float, com: np.ndarray, inertia: np.ndarray) -> None:
        self.mass, self.com, self.inertia = mass, com, inertia

    def add(self, m: float, p: np.ndarray) -> None:
        total = self.mass + m
        com = (self.mass * self.com + m * p) / total
        self.inertia = self.inertia + _shift(self.mass, self.com - com) + _shift(m, p - com)
        self.mass, self.com = total, com

    def remove(self, m: float, p: np.ndarray) -> None:
        rest = self.mass - m
        com = (self.mass * self.com - m * p) / rest
        self.inertia = self.inertia + _shift(self.mass, self.com - com) - _shift(m, p - com)
        self.mass, self.com = rest, com


def _shift(m: float, d: np.ndarray) -> np.ndarray:
    return m * (d @ d * np.eye(3) - np.outer(d, d))


def _second_moment(inertia: np.ndarray) -> np.ndarray:
    return 0.5 * np.trace(inertia) * np.eye(3) - inertia


def _on_axis(tree: Tree, joint: Joint, point: np.ndarray, place: dict, scale: float) -> bool:
    if joint.kind != "revolute":
        return False
    rot, pos = place[joint.child]
    axis = rot @ np.asarray(joint.axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    d = point - pos
    return bool(np.linalg.norm(d - (d @ axis) * axis) <= 1e-12 * scale)


def gazebo_tree(tree: Tree, carriers: Collection[str] = ()) -> tuple[Tree, tuple[PointMass, ...]]:
    """The tree with a point mass moved onto every massless link (see the module text).

    Parameters
    ----------
    tree : Tree
        The chain as a tree (masses kg, positions m, inertias kg·m²).
    carriers : collection of str
        Bodies on which movable joints will be hung later (a spliced robot's rest): a massless
        one welded to a massive body gets a point mass too.

    Returns
    -------
    (Tree, tuple of PointMass)
        The tree with the changed bodies (the others are the same objects) and the moves, in
        the order they were made; no moves (and the same tree) when no link is massless.

    Raises
    ------
    ExportError
        A massless link with no point common to it and a massive body on every joint axis
        between them, or a donor whose remaining inertia would not be physically valid.
    """
    owner = lump_fixed(tree)[1]
    bodies = tree.bodies
    place = tree.world_placements()
    state: dict[str, _State] = {}
    for body in tree.chain.bodies:
        rot, pos = place[body.name]
        state[body.name] = _State(body.mass, pos + rot @ np.asarray(body.com, dtype=float),
                                  rot @ inertia_matrix(body.inertia) @ rot.T)
    members: dict[str, list[str]] = {}
    for b, o in owner.items():
        members.setdefault(o, []).append(b)
    down: dict[str, list[Joint]] = {}
    up: dict[str, Joint] = {}
    for j in tree.movable:
        down.setdefault(owner[j.parent], []).append(j)
        up[j.child] = j
    scale = max(1.0, *(float(np.abs(p).max()) for _, p in place.values()))

    def group_mass(g: str) -> float:
        return sum(bodies[b].mass for b in members[g])

    def massless(g: str) -> bool:     # as written: a link given a point mass gives none on
        return group_mass(g) <= SDFORMAT_MIN_MASS

    def search_down(g: str, point: np.ndarray) -> str | None:
        for j in down.get(g, []):
            if not _on_axis(tree, j, point, place, scale):
                continue
            if not massless(j.child):
                return j.child
            found = search_down(j.child, point)
            if found is not None:
                return found
        return None

    def search_up(g: str, point: np.ndarray) -> str | None:
        while g in up:
            j = up[g]
            if not _on_axis(tree, j, point, place, scale):
                return None
            g = owner[j.parent]
            if not massless(g):
                return g
        return None

    moves: list[PointMass] = []
    # (δ kg, point in the body's own frame m) given to each target: added in its own frame, so
    # a massless target gets its centre of mass exactly at the point and its inertia unchanged
    received: dict[str, list[tuple[float, np.ndarray]]] = {}
    for g in [g for g in dict.fromkeys(owner.values()) if massless(g)]:
        donor = target = None
        point = np.zeros(3)
        for j in down.get(g, []):
            point = place[j.child][1]
            donor = search_down(j.child, point) if massless(j.child) else j.child
            if donor is not None and _on_axis(tree, j, point, place, scale):
                target, local = j.parent, np.asarray(j.origin, dtype=float)
                break
            donor = None
        if donor is None and g in up:
            point = place[g][1]
            donor, target, local = search_up(g, point), g, np.zeros(3)
        if donor is None or target is None:
            raise ExportError(
                f"link {g!r} has no mass ({group_mass(g)!r} kg; SDFormat drops a link of <= "
                f"{SDFORMAT_MIN_MASS} kg) and no point common to it and a body heavier than "
                "that on every joint axis between them, so it cannot be given a mass for "
                "Gazebo without changing the dynamics; give it a mass in the spec")
        # the body that takes the move: the donor link's own body first, then the heaviest
        candidates = sorted((b for b in members[donor] if b not in received),
                            key=lambda b: (b != donor, -state[b].mass))
        failures = []
        for source in candidates:
            delta = max(MASS_FRACTION * bodies[source].mass, MIN_POINT_MASS)
            problem = _removal_problem(state[source], delta, point)
            if problem is None:
                break
            failures.append(f"{source!r}: {problem}")
        else:
            raise ExportError(
                f"no body of link {donor!r} can give link {g!r} a mass for Gazebo ("
                + "; ".join(failures) + f"); give {g!r} a mass in the spec")
        state[source].remove(delta, point)
        state[target].add(delta, point)
        received.setdefault(target, []).append((delta, local))
        moves.append(PointMass(source, target, delta, _xyz(local), _local(place[source], point)))
    # libsdformat 12 also drops a massless body welded by a fixed joint when joints hang from
    # it (an arm's flexible link's ``tip`` carrying the next motor): give it δ from the
    # heaviest body of the same rigid group, at its own origin (no dynamics change at all)
    carries_joint: set[str] = set(carriers)  # bodies with a movable joint below them
    for j in reversed(tree.chain.joints):
        if j.role != "fixed" or j.child in carries_joint:
            carries_joint.add(j.parent)
    for j in tree.chain.joints:
        b = j.child
        if j.role != "fixed" or b not in carries_joint or state[b].mass > SDFORMAT_MIN_MASS:
            continue
        point = place[b][1]
        candidates = sorted((m for m in members[owner[b]] if m != b and m not in received),
                            key=lambda m: -state[m].mass)
        for source in candidates:
            delta = max(MASS_FRACTION * bodies[source].mass, MIN_POINT_MASS)
            if _removal_problem(state[source], delta, point) is None:
                break
        else:
            raise ExportError(f"body {b!r} has no mass and no body welded to it can give it one "
                              "for Gazebo; give it a mass in the spec")
        state[source].remove(delta, point)
        state[b].add(delta, point)
        received.setdefault(b, []).append((delta, np.zeros(3)))
        moves.append(PointMass(source, b, delta, (0.0, 0.0, 0.0), _local(place[source], point)))
    if not moves:
        return tree, ()
    sources = {m.source for m in moves}
    new_bodies = tuple(_body(b, state[b.name], place[b.name]) if b.name in sources
                       else _with_points(b, received[b.name]) if b.name in received else b
                       for b in tree.chain.bodies)
    chain = replace(tree.chain, bodies=new_bodies)
    return replace(tree, chain=chain), tuple(moves)


def _removal_problem(s: _State, delta: float, point: np.ndarray) -> str | None:
    """Why removing ``delta`` kg at ``point`` from ``s`` is not physical, or None if it is."""
    if not s.mass - delta > SDFORMAT_MIN_MASS:
        return f"{s.mass!r} kg is too light to give {delta!r} kg"
    trial = _State(s.mass, s.com, s.inertia)
    trial.remove(delta, point)
    scale = np.trace(_second_moment(s.inertia)) + s.mass * float((point - s.com) @ (point - s.com))
    sigma = np.linalg.eigvalsh(_second_moment(trial.inertia))
    if sigma[0] < -1e-12 * scale:
        return (f"taking {delta!r} kg leaves a second-moment eigenvalue {sigma[0]:.3g} kg·m² < 0 "
                "(not a physical inertia)")
    return None


def _local(frame: tuple[np.ndarray, np.ndarray], point: np.ndarray) -> tuple[float, float, float]:
    rot, pos = frame
    x = rot.T @ (point - pos)
    return (float(x[0]), float(x[1]), float(x[2]))


def _xyz(x: np.ndarray) -> tuple[float, float, float]:
    return (float(x[0]), float(x[1]), float(x[2]))


def _with_points(body: Body, points: list[tuple[float, np.ndarray]]) -> Body:
    """``body`` with point masses (kg, at points of its own frame, m) added."""
    s = _State(body.mass, np.asarray(body.com, dtype=float), inertia_matrix(body.inertia))
    for delta, p in points:
        if s.mass == 0.0 or np.array_equal(p, s.com):   # exact: the centre of mass is the
            s.mass, s.com = s.mass + delta, p.copy()        # point, the inertia unchanged
        else:
            s.add(delta, p)
    return _body(body, s, (np.eye(3), np.zeros(3)))


def _body(body: Body, s: _State, frame: tuple[np.ndarray, np.ndarray]) -> Body:
    rot = frame[0]
    i = rot.T @ s.inertia @ rot
    inertia = (float(i[0, 0]), float(i[1, 1]), float(i[2, 2]), float(i[0, 1]), float(i[0, 2]),
               float(i[1, 2]))
    return replace(body, mass=float(s.mass), com=_local(frame, s.com), inertia=inertia)


def gazebo_chain(chain: Chain) -> tuple[Chain, tuple[PointMass, ...]]:
    """:func:`gazebo_tree` of a chain: (the chain with the point masses moved, the moves)."""
    tree, moves = gazebo_tree(chain_tree(chain))
    return tree.chain, moves
