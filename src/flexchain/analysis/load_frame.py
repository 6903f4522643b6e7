"""A static equilibrium seen in the load's frame and in the flexible link's own frame.

For a link at any pose (alone, or mounted in a robot by :mod:`flexchain.robots.mount`): the tip
displacement along the applied load, and the displacement of the link's free end in the link's
axes (x along the undeformed link): deflection perpendicular to it, shortening along it. Beside
them, linear Euler-Bernoulli theory for the same loads resolved in the link's axes: the tip
force and moment (the applied load moved to the link's end, plus the weight of everything the
link carries beyond its end), and the weight of the beam itself as a uniform load:

    w_z(L) = F_z L³/(3 EI_y) + q_z L⁴/(8 EI_y) − M_y L²/(2 EI_y),
    w_y(L) = F_y L³/(3 EI_z) + q_y L⁴/(8 EI_z) + M_z L²/(2 EI_z),

counted only in the directions the chain can bend (z for a planar ``"vertical"`` link, y for a
planar ``"lateral"`` one, both for a spatial link). SI units: m, N, N·m.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from flexchain.chain.chain import node_joints
from flexchain.description.beam import Beam
from flexchain.errors import URDFError

if TYPE_CHECKING:  # pragma: no cover
    from flexchain.analysis.statics import StaticResult
    from flexchain.description.link import FlexibleLink
    from flexchain.model.core import ChainModel

__all__ = ["static_summary"]


def _link_of(fm: ChainModel) -> FlexibleLink:
    """The flexible link whose tip is the model's tip frame, else the only (or last) one."""
    if not fm.links:
        raise URDFError("the model records no flexible link (no flexchain metadata)")
    for link in fm.links:
        if f"{link.name_prefix}tip" == fm.tip_frame:
            return link
    return fm.links[-1]


def _bends(link: FlexibleLink) -> tuple[bool, bool]:
    """(bends in y, bends in z) of the link's axes: a spatial link both ways, a planar one in
    its plane."""
    if link.bending != "planar":
        return (True, True)
    return {"vertical": (False, True), "lateral": (True, False)}.get(link.plane, (True, True))


def static_summary(fm: ChainModel, eq: StaticResult) -> dict[str, Any]:
    """Tip displacement along the load and in the link's frame, beside beam theory (m).

    Parameters
    ----------
    fm : FlexModel
        The model (a flexible link alone, or a robot with one mounted).
    eq : StaticResult
        An equilibrium of ``fm`` (its load and gravity setting are used).

    Returns
    -------
    dict
        ``load_direction`` (world unit vector of the tip force, else of gravity, else None),
        ``tip_displacement_along_load`` (m), ``link`` (its name prefix), ``link_axes`` (3×3,
        columns: the link's x, y, z in the world), ``link_end_displacement_local`` (m, link
        axes), ``deflection`` (perpendicular to the link, m), ``shortening`` (along it, m),
        ``euler_bernoulli_local`` (m, link axes), ``euler_bernoulli_deflection`` (m) and
        ``euler_bernoulli_along_load`` (m; these three are None when the tip frame is part-way
        along the link or the beam is stepped or tapered), and ``link_alone`` (the model is the
        link and nothing else). A tip frame on another branch of a robot does not load the link.
    """
    link = _link_of(fm)
    p = link.name_prefix
    model, data = fm.model, fm.data
    n = link.segments
    q = eq.q
    q0 = np.where(fm.elastic, fm.q_ref, q)        # unloaded, actuated joints held
    names = (f"{p}clamp", f"{p}tip", f"{p}seg{n}")
    for name in names:
        if not model.existFrame(name):
            raise URDFError(f"frame {name!r} of flexible link {p!r} is missing from the model")
    clamp, end, last = (model.getFrameId(x) for x in names)

    pin.framesForwardKinematics(model, data, q0)
    axes = data.oMf[clamp].rotation.copy()
    end0 = data.oMf[end].translation.copy()
    tip0 = (data.oMi[fm.tip_joint] * fm.tip_placement).translation.copy()
    length = link.beam.length
    piece = length - float(link.joint_positions()[-1])
    last_com = data.oMf[last].act(np.array([piece / 2, 0.0, 0.0]))
    pin.framesForwardKinematics(model, data, q)
    end1 = data.oMf[end].translation.copy()
    local = axes.T @ (end1 - end0)

    force = np.asarray(eq.tip_force, dtype=float)
    moment = np.asarray(eq.tip_moment, dtype=float)
    gravity = fm.gravity if eq.gravity else np.zeros(3)
    direction = None
    if np.any(force):
        direction = force / np.linalg.norm(force)
    elif np.any(gravity):
        direction = gravity / np.linalg.norm(gravity)

    # loads at the link's end (world axes), linear theory: the undeformed geometry
    suffixes = [suffix for suffix, _ in node_joints(link)]

    def node(i: int) -> list[int]:
        """Joint ids at node i (one bending joint, or a spatial link's three, plus axial)."""
        return [model.getJointId(f"{p}j{i}{s}") for s in suffixes
                if model.existJointName(f"{p}j{i}{s}")]

    end_node = node(n)
    if not end_node:
        raise URDFError(f"the joints of node {n} of flexible link {p!r} are missing from the "
                        "model")
    j_last = min(end_node)                 # the first in chain order: its subtree is the end's
    upstream = {j for i in range(1, n) for j in node(i)}
    mid_span = fm.tip_joint in upstream           # the load acts part-way along the link
    through = fm.tip_joint in set(model.subtrees[j_last])
    f_end = force.copy() if through else np.zeros(3)
    m_end = moment + np.cross(tip0 - end0, force) if through else np.zeros(3)
    beam_weight = np.zeros(3)
    if eq.gravity:
        pin.forwardKinematics(model, data, q0)
        m_sub, moment_sub = 0.0, np.zeros(3)
        for k in model.subtrees[j_last]:
            inertia = model.inertias[k]
            m_sub += inertia.mass
            moment_sub += inertia.mass * data.oMi[k].act(inertia.lever)
        c_sub = moment_sub / m_sub if m_sub > 0 else np.zeros(3)
        m_last = fm.info.masses.get(f"{p}seg{n}", 0.0)
        m_beyond = m_sub - m_last
        if m_beyond > 1e-12 * max(m_sub, 1e-300):
            c_beyond = (m_sub * c_sub - m_last * last_com) / m_beyond
            f_end += m_beyond * gravity
            m_end += np.cross(c_beyond - end0, m_beyond * gravity)
        piece_mass = math.fsum(fm.info.masses.get(name, 0.0) for name in
                               [f"{p}clamp"] + [f"{p}seg{i}" for i in range(1, n + 1)])
        beam_weight = piece_mass / length * gravity      # N/m
    f, mo, w = axes.T @ f_end, axes.T @ m_end, axes.T @ beam_weight
    bend_y, bend_z = _bends(link)
    theory = np.zeros(3)
    beam = link.beam
    if isinstance(beam, Beam):
        ei_y, ei_z = beam.EI, beam.EI_z
        if bend_z:
            theory[2] = (f[2] * length**3 / (3 * ei_y) + w[2] * length**4 / (8 * ei_y)
                         - mo[1] * length**2 / (2 * ei_y))
        if bend_y:
            theory[1] = (f[1] * length**3 / (3 * ei_z) + w[1] * length**4 / (8 * ei_z)
                         + mo[2] * length**2 / (2 * ei_z))
    along = None if direction is None else float(eq.tip_displacement @ direction)
    theory_along = None if direction is None else float((axes @ theory) @ direction)
    if mid_span or not isinstance(beam, Beam):     # the uniform end-load formulas do not apply
        theory_local: list[float] | None = None
        theory_perp: float | None = None
        theory_along = None
    else:
        theory_local, theory_perp = theory.tolist(), float(np.hypot(theory[1], theory[2]))
    alone = link_alone(fm)
    return {
        "load_direction": None if direction is None else direction.tolist(),
        "tip_displacement_along_load": along,
        "link": p,
        "link_axes": axes.tolist(),
        "link_end_displacement_local": local.tolist(),
        "deflection": float(np.hypot(local[1], local[2])),
        "shortening": float(-local[0]),
        "euler_bernoulli_local": theory_local,
        "euler_bernoulli_deflection": theory_perp,
        "euler_bernoulli_along_load": theory_along,
        "link_alone": bool(alone),
    }


def link_alone(fm: ChainModel) -> bool:
    """True when the model is one flexible link (clamped, or on its own hub) and nothing else.

    False for an arm or a link mounted in a robot: every coordinate must belong to the link's
    own joints (one per node and bending/torsion/stretch degree of freedom, plus the hub).
    """
    if len(fm.links) != 1 or fm.arm is not None:
        return False
    link = fm.links[0]
    own = link.segments * len(node_joints(link)) + (0 if link.hub is None else 1)
    return bool(fm.nv == own)
