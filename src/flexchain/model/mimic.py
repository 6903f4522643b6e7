"""Mimic joints of a URDF: the mimicking joint follows the joint it mimics, with no coordinate.

A ``<mimic joint="a" multiplier="m" offset="c"/>`` element says that a joint b follows another,
q_b = m·q_a + c (rad or m; m = 1 and c = 0 when omitted). :func:`flexchain.load` honours it by
default (``mimic="follow"``): Pinocchio builds the model with the relation
(``buildModelFromXML(..., mimic=True)``, Pinocchio >= 3.4, stack-of-tasks/pinocchio PR #2441),
so b has no coordinate of its own and q holds one entry per independent joint. A chain of
mimics (c mimics b, which mimics a) is collapsed to c mimicking a first, which Pinocchio's parser
does not do itself.

Pinocchio's (4.1) forward kinematics, Jacobians, RNEA, generalized gravity and static torque take
mimic joints; its ABA, ABA and RNEA derivatives, static-torque and gravity derivatives and energies
refuse them ("This algorithm does not support Joint Mimic type"), ``computeCoriolisMatrix`` returns
a wrong matrix for them, and ``crba`` is right only on a fresh ``Data`` (a second call adds to the
first's result); the test suite shows each. :class:`MimicAlgorithms` computes those on the model
without the relation (one coordinate per joint, q_full = G q + c with the constant coupling matrix
G) and projects: M = Gᵀ M_full G + armature, forces Gᵀ τ_full, derivatives Gᵀ (∂τ_full) G, Coriolis
Gᵀ C_full G (exact, as G is constant); the armature and the damping are projected the same way by
:class:`~flexchain.FlexModel` (A = Gᵀ A_full G: a mimicking rotor adds m²·A_b to its leader's). A
singular M (a coordinate that moves no mass) is refused with
:class:`~flexchain.errors.SingularInertiaError`, not a raw LinAlgError. Every FlexModel algorithm
calls Pinocchio through ``FlexModel.algorithms``, which is this object for a model with mimic
joints and the ``pinocchio`` module otherwise.

The generalized force u on a mimicked coordinate (an actuator torque from the statics, an
input of the linear model) is the work-conjugate of that coordinate, u = Gᵀ τ_full summed over
the joint and its mimics: what one motor on the mimicked joint must give when the mimic
follows through a lossless transmission (N·m or N).

What cannot be honoured is refused with a :class:`~flexchain.errors.URDFError` naming the joint
(a spring on a mimicking joint or on a mimicked one, a mimic of an unknown or fixed joint, a
cycle of mimics). ``mimic="independent"`` loads every mimicking joint as an independent
coordinate instead and says so with a :class:`MimicJointWarning`; the URDF text keeps ``<mimic>``
either way, so other tools see the relation.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import pinocchio as pin
import scipy.linalg
from lxml import etree

from flexchain.errors import MimicJointWarning, SpecError, URDFError
from flexchain.io.urdf_read import parse_float, parse_xml
from flexchain.model.kinematics import ancestor_mask, dead_load_derivative

__all__ = ["MimicJointWarning", "MimicRelation", "MimicAlgorithms", "MIMIC_MODES",
           "mimic_joints", "mimic_relations", "warn_mimic"]

MimicMode = Literal["follow", "independent"]
#: The values of ``mimic=`` in :func:`flexchain.load`.
MIMIC_MODES: tuple[str, ...] = ("follow", "independent")


@dataclass(frozen=True)
class MimicRelation:
    """q[joint] = multiplier · q[mimicked] + offset (rad or m)."""

    joint: str
    mimicked: str
    multiplier: float
    offset: float


def mimic_joints(text: str) -> dict[str, str]:
    """The mimicking joints of a URDF text, each mapped to the joint it mimics (as written)."""
    if "mimic" not in text:
        return {}
    return {r.joint: r.mimicked for r in _written(parse_xml(text))}


def mimic_relations(text: str) -> tuple[MimicRelation, ...]:
    """Every mimic relation of a URDF, chains collapsed onto an independent joint.

    Raises
    ------
    URDFError
        A mimic of a joint that does not exist or is fixed, a non-finite multiplier or offset,
        or a cycle of mimics.
    """
    if "mimic" not in text:
        return ()
    return _collapse(parse_xml(text))


def _number(el: etree._Element, attr: str, default: float, joint: str) -> float:
    return parse_float(el.get(attr), f"<mimic {attr}> of joint {joint!r}", default)


def _written(root: etree._Element) -> list[MimicRelation]:
    out = []
    for joint in root.findall("joint"):
        el = joint.find("mimic")
        if el is None:
            continue
        name = str(joint.get("name"))
        out.append(MimicRelation(name, str(el.get("joint")), _number(el, "multiplier", 1.0, name),
                                 _number(el, "offset", 0.0, name)))
    return out


def _collapse(root: etree._Element) -> tuple[MimicRelation, ...]:
    types = {str(j.get("name")): j.get("type") for j in root.findall("joint")}
    direct = {r.joint: r for r in _written(root)}
    out = []
    for rel in direct.values():
        if rel.mimicked not in types:
            raise URDFError(f"joint {rel.joint!r} mimics {rel.mimicked!r}, which is not a joint "
                            "of the URDF")
        m, c, target, seen = rel.multiplier, rel.offset, rel.mimicked, [rel.joint]
        while target in direct:                       # q_t = m_t q_u + c_t
            if target in seen:
                raise URDFError(f"mimic joints form a cycle: {' -> '.join(seen + [target])}")
            seen.append(target)
            up = direct[target]
            m, c, target = m * up.multiplier, m * up.offset + c, up.mimicked
            if target not in types:
                raise URDFError(f"joint {up.joint!r} mimics {target!r}, which is not a joint "
                                "of the URDF")
        if types[target] not in ("revolute", "prismatic", "continuous"):
            raise URDFError(f"joint {rel.joint!r} mimics {target!r}, a {types[target]} joint; a "
                            "mimicked joint must be revolute or prismatic")
        out.append(MimicRelation(rel.joint, target, m, c))
    return tuple(out)


def follow_text(text: str, relations: tuple[MimicRelation, ...]) -> str:
    """The URDF text with every ``<mimic>`` pointing at an independent joint (chains collapsed),
    for Pinocchio's parser; the text is returned unchanged when there is no chain."""
    root = parse_xml(text)
    by_name = {r.joint: r for r in relations}
    changed = False
    for joint in root.findall("joint"):
        el = joint.find("mimic")
        rel = by_name.get(str(joint.get("name")))
        if el is None or rel is None or el.get("joint") == rel.mimicked:
            continue
        el.set("joint", rel.mimicked)
        el.set("multiplier", repr(rel.multiplier))
        el.set("offset", repr(rel.offset))
        changed = True
    return etree.tostring(root, encoding="unicode") if changed else text


def check_mode(mimic: Any) -> MimicMode:
    if mimic not in MIMIC_MODES:
        raise SpecError("mimic", mimic, "'follow' (the mimicking joint has no coordinate) or "
                                        "'independent' (it has its own)")
    return mimic


def check_springs(relations: tuple[MimicRelation, ...], stiffness: dict[str, float]) -> None:
    """Refuse a spring on a mimicking or a mimicked joint (one coordinate cannot be both a
    driven joint's and an elastic joint's)."""
    for rel in relations:
        for name in (rel.joint, rel.mimicked):
            if name in stiffness:
                raise URDFError(f"joint {name!r} carries a spring and takes part in the mimic "
                                f"relation {rel.joint!r} = {rel.multiplier!r}·{rel.mimicked!r} "
                                f"+ {rel.offset!r}, which flexchain cannot honour; load with "
                                "mimic='independent' or remove the <mimic> element")


def warn_mimic(text: str, stacklevel: int = 3) -> dict[str, str]:
    """Warn (:class:`MimicJointWarning`) that the URDF's mimic joints are loaded as independent
    coordinates, if it has any; return them."""
    found = mimic_joints(text)
    if found:
        pairs = ", ".join(f"{name!r} (mimics {other!r})" for name, other in found.items())
        warnings.warn(f"the URDF has mimic joints that this FlexModel treats as independent "
                      f"coordinates (mimic='independent'), not following the joint they mimic: "
                      f"{pairs}; give them equal commands yourself, or load with "
                      "mimic='follow'", MimicJointWarning, stacklevel=stacklevel)
    return found


def _sym(m: np.ndarray) -> np.ndarray:
    return np.triu(m) + np.triu(m, 1).T


class MimicAlgorithms:
    """Pinocchio's algorithms for a model with mimic joints (same names and signatures).

    The algorithms Pinocchio computes right with mimic joints are Pinocchio's own (attribute
    access falls through to the ``pinocchio`` module); the others are computed on ``full``, the
    model without the relations, and projected with the coupling q_full = G q + c. The model
    passed in is the mimic model: its gravity and armature (on the independent coordinates,
    kg·m²) are used, and its ``data`` receives what Pinocchio's own function would leave there
    (``ddq``, ``Minv``, ``ddq_dq``, ``ddq_dv``, and the joint placements).

    Attributes
    ----------
    full : pinocchio.Model
        The model with every mimicking joint as an independent joint.
    G : numpy.ndarray
        Coupling matrix (full nv × nv): v_full = G v.
    offset : numpy.ndarray
        c in q_full = G q + c, rad or m.
    """

    def __init__(self, full: pin.Model, reduced: pin.Model) -> None:
        names_full = [full.names[j] for j in range(full.njoints)]
        names_red = [reduced.names[j] for j in range(reduced.njoints)]
        if names_full != names_red:   # pragma: no cover - both parse the same tree
            raise URDFError("Pinocchio ordered the joints differently with and without mimic "
                            "joints")
        self.full, self.full_data = full, full.createData()
        g = np.zeros((full.nv, reduced.nv))
        c = np.zeros(full.nq)
        mimicked = dict(zip(reduced.mimicking_joints, reduced.mimicked_joints, strict=True))
        for jid in range(1, full.njoints):
            row = full.idx_vs[jid]
            if full.nvs[jid] != 1:   # pragma: no cover - urdf_read refuses such joints
                raise URDFError(f"joint {full.names[jid]!r} has {full.nvs[jid]} coordinates")
            if jid in mimicked:
                joint = reduced.joints[jid].extract()
                g[row, reduced.idx_vs[mimicked[jid]]] = joint.scaling
                c[full.idx_qs[jid]] = joint.offset
            else:
                g[row, reduced.idx_vs[jid]] = 1.0
        self.G, self.offset = g, c
        self._gt = np.ascontiguousarray(g.T)


        self._ancestors = ancestor_mask(full)

    def __getattr__(self, name: str) -> Any:
        return getattr(pin, name)

    # -- coordinates ------------------------------------------------------------------------------
    def q_full(self, q: np.ndarray) -> np.ndarray:
        """Configuration of the full model, q_full = G q + c (rad, m)."""
        return self.G @ q + self.offset

    def v_full(self, v: np.ndarray) -> np.ndarray:
        """Velocity (or acceleration) of the full model, G v."""
        return self.G @ v

    def _sync(self, model: pin.Model) -> None:
        self.full.gravity = pin.Motion(model.gravity)

    def _mass(self, model: pin.Model, qf: np.ndarray) -> np.ndarray:
        m = self._gt @ _sym(pin.crba(self.full, self.full_data, qf)) @ self.G
        m[np.diag_indices_from(m)] += model.armature
        return m

    # -- what Pinocchio refuses or gets wrong with mimic joints ------------------------------------
    def crba(self, model: pin.Model, data: pin.Data, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia Gᵀ M_full G + armature (kg·m², m, both triangles), also in
        ``data.M``. Pinocchio 4.1's own CRBA with mimic joints is right on a fresh ``Data``
        only: a second call adds to what the first left (tests/model/test_mimic.py)."""
        m = self._mass(model, self.q_full(q))
        data.M = m
        return m

    def aba(self, model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray,
            tau: np.ndarray, fext: Any = None) -> np.ndarray:
        """Accelerations solving (Gᵀ M G + armature) a = τ − Gᵀ b(q, v, fext)."""
        self._sync(model)
        qf, vf = self.q_full(q), self.v_full(v)
        zero = np.zeros(self.full.nv)
        bias = (pin.rnea(self.full, self.full_data, qf, vf, zero) if fext is None
                else pin.rnea(self.full, self.full_data, qf, vf, zero, fext))
        m = self._mass(model, qf)
        try:
            a = scipy.linalg.solve(m, np.asarray(tau) - self._gt @ bias, assume_a="pos")
        except np.linalg.LinAlgError:     # a coordinate that moves no mass, or a singular M
            from flexchain.model.dynamics import coordinate_names, singular_inertia

            raise singular_inertia(m, coordinate_names(model)) from None
        pin.forwardKinematics(model, data, q, v)
        data.ddq = a
        return a

    def computeABADerivatives(self, model: pin.Model, data: pin.Data, q: np.ndarray,
                              v: np.ndarray, tau: np.ndarray, fext: Any = None) -> None:
        """Sets ``data.ddq``, ``data.Minv``, ``data.ddq_dq``, ``data.ddq_dv``."""
        a = self.aba(model, data, q, v, tau, fext)
        qf, vf, af = self.q_full(q), self.v_full(v), self.v_full(a)
        if fext is None:
            dq, dv, _ = pin.computeRNEADerivatives(self.full, self.full_data, qf, vf, af)
        else:
            dq, dv, _ = pin.computeRNEADerivatives(self.full, self.full_data, qf, vf, af, fext)
        minv = np.linalg.inv(self._mass(model, qf))
        data.Minv = minv
        data.ddq_dq = -minv @ (self._gt @ dq @ self.G)
        data.ddq_dv = -minv @ (self._gt @ dv @ self.G)
        data.ddq = a

    def computeStaticTorqueDerivatives(self, model: pin.Model, data: pin.Data, q: np.ndarray,
                                       fext: Any) -> np.ndarray:
        self._sync(model)
        d = pin.computeStaticTorqueDerivatives(self.full, self.full_data, self.q_full(q), fext)
        return np.asarray(self._gt @ d @ self.G)

    def computeGeneralizedGravityDerivatives(self, model: pin.Model, data: pin.Data,
                                             q: np.ndarray) -> np.ndarray:
        self._sync(model)
        d = pin.computeGeneralizedGravityDerivatives(self.full, self.full_data, self.q_full(q))
        return np.asarray(self._gt @ d @ self.G)

    def computeCoriolisMatrix(self, model: pin.Model, data: pin.Data, q: np.ndarray,
                              v: np.ndarray) -> np.ndarray:
        c = pin.computeCoriolisMatrix(self.full, self.full_data, self.q_full(q), self.v_full(v))
        return np.asarray(self._gt @ c @ self.G)

    def computeKineticEnergy(self, model: pin.Model, data: pin.Data, q: np.ndarray,
                             v: np.ndarray) -> float:
        """½ vᵀ M v (J) with the armature, as Pinocchio's (which counts ½ vᵀ A v too)."""
        v = np.asarray(v, dtype=float)
        return float(pin.computeKineticEnergy(self.full, self.full_data, self.q_full(q),
                                              self.v_full(v))) + 0.5 * float(
            v @ (np.asarray(model.armature) * v))

    def computePotentialEnergy(self, model: pin.Model, data: pin.Data, q: np.ndarray) -> float:
        """Gravity potential (J); also runs the mimic model's forward kinematics, as Pinocchio's."""
        self._sync(model)
        pin.forwardKinematics(model, data, q)
        return float(pin.computePotentialEnergy(self.full, self.full_data, self.q_full(q)))

    def dead_load_tangent(self, q: np.ndarray, joint: int, point: np.ndarray,
                          force: np.ndarray, moment_o: np.ndarray) -> np.ndarray:
        """∂(Jᵀ w)/∂q (N·m/rad) of a world-fixed wrench at a point moving with ``joint``,
        computed on the full model and projected, Gᵀ (∂τ_full) G."""


        qf = self.q_full(q)
        pin.computeJointJacobians(self.full, self.full_data, qf)
        jac = pin.getJointJacobian(self.full, self.full_data, joint, pin.ReferenceFrame.WORLD)
        d = dead_load_derivative(jac, point, force, moment_o, self._ancestors)
        return np.asarray(self._gt @ d @ self.G)


def build_models(text: str, mode: MimicMode, stiffness: dict[str, float]
                 ) -> tuple[pin.Model, MimicAlgorithms | None]:
    """The Pinocchio model of a URDF text, with its mimic relations honoured (``"follow"``) or
    not (``"independent"``, with a :class:`MimicJointWarning`), and the algorithms to use."""
    relations = mimic_relations(text) if mode == "follow" else ()
    if mode == "independent":
        warn_mimic(text, stacklevel=5)
    try:
        full = pin.buildModelFromXML(text)
        if not relations:
            return full, None
        check_springs(relations, stiffness)
        reduced = pin.buildModelFromXML(follow_text(text, relations), mimic=True)
    except (RuntimeError, ValueError) as exc:
        if isinstance(exc, URDFError):
            raise
        raise URDFError(f"Pinocchio could not build a model from the URDF: {exc}") from None
    return reduced, MimicAlgorithms(full, reduced)
