"""Static equilibrium of a FlexModel under tip loads and gravity, by load continuation.

The equilibrium of the elastic joints is

    r(q, λ) = K (q − q_ref) + λ τ₁(q) = 0,      τ₁(q) = g(q) − Jᵀ(q) w,

(actuated joints are held where they are, and the torque they must give is reported), with the
load fraction λ going from 0 (the unloaded shape) to 1. Newton's tangent is K + λ ∂τ₁/∂q.
Pinocchio's ``computeStaticTorqueDerivatives`` treats the external forces as fixed in the joint
frames, which is the right tangent for a *follower* load; a *dead* load (fixed in the world, like a
hanging weight) needs the derivative of the joint axes and of the moment arm as well, computed
here from the world Jacobian:

    ∂τ_i/∂q_k = [k ≼ i] (S_k ×ₘ S_i)·f_O + ω_i·((∂p/∂q_k) × f),

with S_k = (v_k, ω_k) the k-th column of the world Jacobian, f_O = (f, m + p × f) the wrench
about the world origin and ∂p/∂q_k = v_k + ω_k × p.

A large load has several equilibria, and Newton at the full load from the straight shape can land
on an unstable or disconnected one (a beam curled through 270°). The answer wanted is the one a
slowly growing load reaches, so the load is applied by continuation from the unloaded shape:

* a tangent predictor q' = −T⁻¹ τ₁ sizes each increment so that no body turns by more than
  ``max_rotation_step`` (adaptive: the increment grows after easy steps, is cut after failed
  ones), and a corrector that moves a body by more than twice that is refused;
* for a load without potential (no energy to check) every step is checked on the path: along a
  connected path Δq ≈ h (q'₀ + q'₁)/2, and a corrector that misses this by more than half the
  tangent-predicted motion h q' jumped over a limit point and is cut; at the fold the increment
  then falls below a floor (:data:`~flexchain.analysis.continuation.MIN_LOAD_STEP`) and
  :class:`StaticSolveError` names the limit point;
* a Newton corrector with a backtracking line search on the potential energy;
* for a conservative load (dead force and gravity) every step is checked on the energy: along a
  connected path Π(λ) = U(q) + λ W(q) has Π' = W and Π'' = τ₁·q', so the end-corrected trapezoid
  ΔΠ ≈ h (W₀ + W₁)/2 + h² (W₀' − W₁')/12 must hold; a jump to another branch breaks it and the step
  is cut. Every accepted point must be an energy minimum (Cholesky of the tangent);
* if the path itself becomes unstable (a bifurcation, e.g. a column past its Euler load) the
  solver follows the buckling mode to the nearest energy minimum, and at a limit point it lets
  the structure snap (energy minimisation at the next load) — both are reported in
  ``StaticResult.fallbacks``.

Stability (:mod:`flexchain.analysis.stability`): for a conservative load the tangent is symmetric
and the equilibrium is stable when it is positive definite (``min_eigenvalue`` is its smallest
eigenvalue). A follower load or a tip moment has no potential and a non-symmetric tangent:
stability is then checked on the undamped linearisation M δq̈ + T δq = 0, stable when every
eigenvalue ω² of M⁻¹T is real and positive up to a growth rate that a modal damping ratio of
0.1 % removes (no divergence, no flutter, :data:`FLUTTER_DAMPING_RATIO`); ``min_eigenvalue`` is
then the smallest eigenvalue of the tangent's symmetric part. An eigenvalue smaller than what the
chain resolves (O(θ²) of ‖T‖, θ the largest joint angle) is neutral, not unstable.

A dead tip moment M alone never buckles a clamped chain statically: its stiffness term
(ω_k × ω_i)·M [k ≺ i] vanishes on the diagonal, so the tangent is K plus a strictly triangular
matrix (in chain order) and its eigenvalues are the springs' (for the Kirchhoff rod: the moment
is M all along, so the shape is the unique solution of an initial-value problem from the clamp);
no equilibrium under a dead moment is refused. Greenhill's twisting-moment thresholds are for
rods held at both ends; a clamped-free rod under a dead moment has none, and only the kinetic
check can find it unstable: a round rod under an axial or oblique moment flutters (its equal
bending frequencies split), a pure bending moment about a principal axis keeps the arc stable in
its plane (the planar link's T = K) and, out of it, up to ML/EI ≈ 1.25π (the lowest out-of-plane
pair collides below 1.5π; measured, converged in N); the full circle ML/EI = 2π flutters with a
pair that converges in N (ω² → about −1.9e3 ± 3.19e4 i 1/s² for a 1 m steel rod of 10 mm
diameter), a chain of 20 segments or fewer splitting it into two real ω², one negative (a
kinetic divergence). A coarse chain (about 10 segments or fewer) can also report an instability
of its own unresolved modes, high in its spectrum; ``stability_detail`` names the unstable mode's
rank by |ω²| so that it can be told apart (refine the chain).

Bounded work: a load float64 cannot solve is refused before any work
(:func:`flexchain.analysis.static_load.check_size`: the non-dimensional load β = G/K ≤ 4.5e11,
the load's moments G ≤ 1e150 N·m), and so is a tip moment whose coil needs more load increments
than ``limits.max_load_increments`` (:meth:`~flexchain.analysis.continuation.Continuation.plan`);
the increments tried and the wall-clock time are checked while the solve runs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
import scipy.linalg

from flexchain.analysis import continuation, stability
from flexchain.analysis.continuation import MIN_ROTATION_STEP, Continuation
from flexchain.analysis.stability import FLUTTER_DAMPING_RATIO
from flexchain.analysis.static_load import StaticLoad, check_size, make_load
from flexchain.analysis.static_result import CONSERVATIVE_CHECK, NONCONSERVATIVE_CHECK, StaticResult
from flexchain.deprecation import removed_keywords
from flexchain.errors import SpecError, StaticSolveError
from flexchain.limits import Limits, resolve
from flexchain.threads import single_threaded_blas
from flexchain.validation import boolean, non_negative, positive, positive_int, real, vector

if TYPE_CHECKING:  # pragma: no cover
    from flexchain.model.core import ChainModel

__all__ = ["StaticResult", "solve", "residual", "tangent", "potential_energy", "METHODS",
           "DEPRECATED_OPTIONS", "FLUTTER_DAMPING_RATIO"]

#: Solution paths of :func:`solve`.
METHODS = ("continuation", "direct")

#: Largest ``rtol`` of :func:`solve`: a residual of 1 % of the load's moments; and the smallest
#: one above 0 (float64's ε: the torques' own round-off).
MAX_RTOL = 1e-2
MIN_RTOL = float(np.finfo(float).eps)
#: Largest joint angle of ``q0``, rad: float64 resolves it to 1e-4 rad there.
MAX_ANGLE = 1e-4 / float(np.finfo(float).eps)
#: Smallest ``min_load_step`` (deprecated) and ``energy_tol`` (deprecated): below them a cut
#: chases a fold, or an energy check asks for, less than float64 resolves.
MIN_STEP_FRACTION = 1e-12

#: Options of :func:`solve` (and of ``FlexModel.static_equilibrium``) that still work, with a
#: DeprecationWarning, for one release, and what they did (measured on the α = P L²/EI = 50 tip
#: load of a 50-segment strip, the connected branch whatever the value).
DEPRECATED_OPTIONS = {
    "energy_tol": "the cost of the solve (1e-4: 5x the Newton iterations of the default 1e-2 "
                  "for the same equilibrium; 1 or 100: the same steps)",
    "max_step_iterations": "the cost of the solve (2: 7x the Newton iterations of the default 12 "
                           "for the same equilibrium; 24 or 100: the same steps)",
    "min_load_step": "the cost and the precision of a refusal at a limit point (1e-2 instead of "
                     "the default 1e-6: the fold of a load without potential at load fraction "
                     "0.714 instead of 0.7246, in 24 Newton iterations instead of 171); "
                     "equilibria are the same",
}


def residual(fm: ChainModel, q: Any, tip_force: Sequence[float] = (0.0, 0.0, 0.0),
             tip_moment: Sequence[float] = (0.0, 0.0, 0.0), gravity: bool = True,
             follower: bool = False) -> np.ndarray:
    """Equilibrium residual K (q − q_ref) + g(q) − Jᵀ(q) w at ``q`` (rad), N·m."""
    load = make_load(fm, tip_force, tip_moment, gravity, follower)
    with fm.gravity_scope(load.gravity):
        return load.residual(fm.check_q(q), 1.0, with_tangent=False)[0].copy()


def tangent(fm: ChainModel, q: Any, tip_force: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0),
            tip_moment: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0), gravity: bool = True,
            follower: bool = False) -> np.ndarray:
    """Tangent stiffness ∂r/∂q (N·m/rad) of :func:`residual` at ``q`` (rad)."""
    load = make_load(fm, tip_force, tip_moment, gravity, follower)
    with fm.gravity_scope(load.gravity):
        t = load.residual(fm.check_q(q), 1.0, with_tangent=True)[1]
        assert t is not None
        return t


def potential_energy(fm: ChainModel, q: Any, tip_force: Sequence[float] = (0.0, 0.0, 0.0),
                     gravity: bool = True) -> float:
    """Total potential energy of a dead tip force and gravity at ``q`` (rad), J.

    Springs ½ (q − q_ref)ᵀ K (q − q_ref) + gravity potential −Σ m g·c (g the model's
    :attr:`~flexchain.model.core.ChainModel.gravity`; zero with every centre c at the base
    origin) − f·p_tip.
    """
    load = make_load(fm, tip_force, (0.0, 0.0, 0.0), gravity, False)
    with fm.gravity_scope(load.gravity):
        return load.energy(fm.check_q(q), 1.0)


@removed_keywords(**DEPRECATED_OPTIONS)
@single_threaded_blas()
def solve(fm: ChainModel, tip_force: Sequence[float] = (0.0, 0.0, 0.0),
          tip_moment: Sequence[float] = (0.0, 0.0, 0.0), *, gravity: bool = True,
          follower: bool = False, q0: Any = None, method: str = "continuation",
          rtol: float = 1e-10, atol: float = 0.0, max_iterations: int = 2000,
          max_rotation_step: float = 0.5, allow_unstable: bool = False,
          max_step_iterations: int | None = None, min_load_step: float | None = None,
          energy_tol: float | None = None, limits: Limits | None = None) -> StaticResult:
    """Solve the static equilibrium of ``fm`` under a tip load and/or gravity.

    The load is applied by continuation from the unloaded shape with adaptive increments, so the
    answer is the equilibrium a slowly growing load reaches (see the module docstring), and it is
    checked to be stable.

    Parameters
    ----------
    fm : FlexModel
        The model.
    tip_force : sequence of 3 float
        Force at the tip point, N; world axes (dead load) or tip axes (``follower``).
    tip_moment : sequence of 3 float
        Moment at the tip, N·m; same axes as the force.
    gravity : bool
        Include gravity (self-weight and payload); it grows with the tip load.
    follower : bool
        The load turns with the tip frame.
    q0 : array_like, optional
        Joint angles, rad: the actuated joints are held at their ``q0`` angle (default: the
        reference). With ``method="direct"`` it is also Newton's starting point.
    method : {"continuation", "direct"}
        ``"continuation"`` (default): from the unloaded shape. ``"direct"``: Newton at the full
        load from ``q0``, which finds an equilibrium near ``q0`` (not necessarily the one a
        growing load reaches); when it fails or ends unstable, continuation takes over (said in
        ``fallbacks``).
    rtol, atol : float
        Converged when ‖r‖∞ ≤ atol + rtol·max(‖K(q − q_ref)‖∞, ‖g − Jᵀw‖∞, G) on the elastic joints
        (N·m), with G = (‖f‖ + total weight)·(chain length) + ‖m‖ the size of the load's moments:
        relative to the spring and load torques, so it holds from micro-beams to cranes.
        ``rtol`` is 0 (``atol`` alone) or in [2.2e-16, 1e-2]; ``atol`` ≥ 0, N·m.
    max_iterations : int
        Newton iterations allowed in total, every load step included.
    max_rotation_step : float
        Largest change of a body's rotation (the sum of the joint angles from the clamp to it)
        the tangent predictor may take in one increment, rad; at least
        :data:`~flexchain.analysis.continuation.MIN_ROTATION_STEP` = 1e-3 rad.
    allow_unstable : bool
        Return a statically unstable equilibrium (with ``stable=False``) instead of raising. Only
        possible for loads without potential (follower loads, tip moments), whose continuation
        path can itself diverge. (Flutter never raises: it is reported in ``stable``.)
    limits : Limits, optional
        Work limits (:class:`flexchain.limits.Limits`): ``max_load_increments`` (increments the
        continuation may plan or try) and ``max_wall_time`` (s); default
        :data:`flexchain.limits.DEFAULT_LIMITS`.

    Returns
    -------
    StaticResult

    Raises
    ------
    SpecError
        An option out of range, or a load float64 cannot solve (β = G/K above 4.5e11 or G above
        1e150 N·m, :func:`flexchain.analysis.static_load.check_size`), before any work.
    InputShapeError
        ``tip_force``, ``tip_moment`` or ``q0`` not a vector of finite real numbers.
    StaticSolveError
        No convergence, a tip moment whose coil needs more than ``limits.max_load_increments``
        increments (before any work), more increments tried than that or more time spent than
        ``limits.max_wall_time``, or the equilibrium reached is statically unstable; carries the
        last iterate, its residual and the iteration count, and the message says what was found.
    """
    limits = resolve(limits)
    load = make_load(fm, tip_force, tip_moment, gravity, follower)
    if not isinstance(method, str) or method not in METHODS:
        raise SpecError("method", method, "one of " + ", ".join(map(repr, METHODS)))
    allow_unstable = boolean("allow_unstable", allow_unstable)
    rtol = _tolerance(rtol)
    atol = non_negative("atol", atol)
    max_iterations = positive_int("max_iterations", max_iterations)
    max_rotation_step = positive("max_rotation_step", max_rotation_step)
    if max_rotation_step < MIN_ROTATION_STEP:
        raise SpecError("max_rotation_step", max_rotation_step,
                        f"a body rotation per load increment >= {MIN_ROTATION_STEP:g} rad (the "
                        f"predictor's error is then about 1e-6 rad already; smaller increments "
                        f"only add work); pass a larger max_rotation_step")
    # deprecated (DEPRECATED_OPTIONS): the continuation's own constants unless given
    max_step_iterations = positive_int("max_step_iterations", continuation.MAX_STEP_ITERATIONS
                                       if max_step_iterations is None else max_step_iterations)
    min_load_step = _fraction("min_load_step", continuation.MIN_LOAD_STEP
                              if min_load_step is None else min_load_step)
    energy_tol = _fraction("energy_tol", continuation.ENERGY_TOL
                           if energy_tol is None else energy_tol)
    guess = fm.neutral() if q0 is None else vector("q0", q0, fm.nq, "rad").copy()
    if guess.size and np.abs(guess).max() > MAX_ANGLE:
        i = int(np.argmax(np.abs(guess)))
        raise SpecError(f"q0[{i}]", float(guess[i]),
                        f"a joint angle of at most {MAX_ANGLE:.3g} rad in size: float64 "
                        f"resolves an angle q to 2.2e-16·|q| only, 1e-4 rad there")
    free = np.flatnonzero(fm.elastic)
    start = guess.copy()
    start[free] = fm.q_ref[free]
    check_size(load, free)
    solver = Continuation(load, free, rtol, atol, max_iterations, max_step_iterations,
                          max_rotation_step, min_load_step, energy_tol, limits)

    with fm.gravity_scope(load.gravity):
        q: np.ndarray | None = None
        if method == "direct":
            ok, qn, _, tn = solver.newton(guess, 1.0, max_iterations)
            if ok and (not load.conservative or solver.positive_definite(tn)):
                q = qn
                solver.steps, solver.lam = 1, 1.0
            else:
                solver.fallbacks.append(
                    "Newton at the full load from q0 "
                    + ("reached an unstable equilibrium" if ok else "did not converge")
                    + "; continuation from the unloaded shape used instead")
        if q is None:
            solver.plan(start)
            q = solver.continuation(start)
            method_used = "continuation"
        else:
            method_used = "direct"
        return _result(fm, load, solver, q, method_used, allow_unstable)


def _tolerance(value: Any) -> float:
    """``rtol``: 0 or a number in [:data:`MIN_RTOL`, :data:`MAX_RTOL`]."""
    valid = (f"0 (atol alone) or a number in [{MIN_RTOL:.3g}, {MAX_RTOL:g}]: a relative "
             f"tolerance above {MAX_RTOL:g} accepts shapes that are no equilibrium, one below "
             f"{MIN_RTOL:.3g} is under float64's round-off")
    x = real("rtol", value, valid)
    if not (x == 0.0 or MIN_RTOL <= x <= MAX_RTOL):
        raise SpecError("rtol", value, valid)
    return x


def _fraction(field: str, value: Any) -> float:
    """A deprecated step option: a number in [:data:`MIN_STEP_FRACTION`, ∞)."""
    x = positive(field, value)
    if x < MIN_STEP_FRACTION:
        raise SpecError(field, value, f"a finite number >= {MIN_STEP_FRACTION:g} (below it the "
                                      f"solver asks for less than float64 resolves)")
    return x


def _result(fm: ChainModel, load: StaticLoad, solver: Continuation, q: np.ndarray, method: str,
            allow_unstable: bool) -> StaticResult:
    free = solver.free
    r, t = load.residual(q, 1.0, with_tangent=True)
    assert t is not None
    rf = r[free]
    norm = float(np.abs(rf).max(initial=0.0))
    tol = solver.tolerance(q, rf, 1.0)
    tf = t[np.ix_(free, free)]
    sym = 0.5 * (tf + tf.T)
    threshold = stability.resolution(tf, fm.stiffness[free], stability.composition_error(fm, q))
    if load.conservative:
        check = CONSERVATIVE_CHECK
        w = stability.lowest(sym, threshold) if free.size else np.zeros(0)
        min_eig = float(w[0]) if free.size else math.inf
        verdict = stability.conservative(w, threshold)
    else:
        check = NONCONSERVATIVE_CHECK
        min_eig = (float(scipy.linalg.eigvalsh(sym, subset_by_index=[0, 0])[0]) if free.size
                   else math.inf)
        m = fm.algorithms.crba(fm.model, fm.data, q)
        m = np.triu(m) + np.triu(m, 1).T
        verdict = stability.kinetic(tf, m[np.ix_(free, free)], threshold)
    stable, static_ok, what = verdict.stable, verdict.static_ok, verdict.detail
    pose = fm.tip_pose(q)
    if not static_ok and not allow_unstable:
        raise StaticSolveError(
            f"the equilibrium reached is unstable ({what}; tip at "
            f"{np.array2string(pose.translation, precision=4)} m)", q, norm, solver.total, 1.0)
    energy = load.energy(q, 1.0) if load.conservative else None
    rotvec = _rotation_vector(fm, q)
    # unloaded: the springs at rest, the actuated joints where they are held
    tip0 = fm.tip_pose(np.where(fm.elastic, fm.q_ref, q)).translation.copy()
    actuator = np.where(fm.elastic, 0.0, r)
    return StaticResult(q=q, tip_position=pose.translation.copy(),
                        tip_rotation=pose.rotation.copy(), converged=True,
                        iterations=solver.total, residual_norm=norm, load_steps=solver.steps,
                        actuator_torque=actuator, tip_position_unloaded=tip0,
                        tip_force=load.force, tip_moment=load.moment, gravity=load.gravity,
                        follower=load.follower, stable=bool(stable), stability_detail=what,
                        neutral_directions=verdict.neutral,
                        min_eigenvalue=min_eig,
                        stability_check=check, energy=energy, tolerance=tol,
                        rejected_steps=solver.rejected, method=method,
                        fallbacks=tuple(solver.fallbacks), tip_rotation_vector=rotvec)


def _lift(r: np.ndarray, prev: np.ndarray) -> np.ndarray:
    """The rotation vector of ``r`` closest to ``prev`` (a continuous lift, rad)."""
    w = np.asarray(pin.log3(r), dtype=float)
    th = float(np.linalg.norm(w))
    if th < 1e-12:
        n = float(np.linalg.norm(prev))
        if n < 1e-12:
            return w
        axis, th = prev / n, 0.0
    else:
        axis = w / th
    k = round((float(axis @ prev) - th) / (2.0 * math.pi))
    return axis * (th + 2.0 * math.pi * k)


#: Most pieces of π/4 a joint's turn is lifted in (:func:`_rotation_vector`): beyond 8192
#: turns about an axis off the rotation so far, the pieces grow and whole turns may be missed.
MAX_LIFT_PIECES = 2**16


def _rotation_vector(fm: ChainModel, q: np.ndarray) -> np.ndarray:
    """Tip rotation vector followed continuously from the clamp along the chain, rad.

    A joint turning about the axis of the rotation so far (every joint of a planar chain) adds
    its angle along that axis; any other turn is followed in pieces of at most π/4
    (:data:`MAX_LIFT_PIECES` at most). A planar chain (every joint of the tip's chain turns about
    one world axis a, the clamp unrotated) is summed at once: w = Σ_k ω_k q_k with ω_k the
    angular columns of the tip's world Jacobian, which is what the joint-by-joint walk adds.
    """
    model, data = fm.model, fm.data
    pin.computeJointJacobians(model, data, q)            # and the forward kinematics
    planar = _planar_sum(fm, q)
    if planar is not None:
        return _lift((data.oMi[fm.tip_joint] * fm.tip_placement).rotation, planar)
    w = np.zeros(3)
    for j in model.supports[fm.tip_joint]:
        if j == 0:
            continue
        before = data.oMi[model.parents[j]] * model.jointPlacements[j]
        w = _lift(before.rotation, w)
        s = np.asarray(data.joints[j].S, dtype=float).reshape(6, -1)
        if s.shape[1] != 1 or model.nvs[j] == 0:      # a mimicking joint: its rotation as is
            w = _lift(data.oMi[j].rotation, w)
            continue
        angle = float(q[model.idx_qs[j]])
        axis = before.rotation @ s[3:, 0]                      # world axis, rad per unit of q
        size = float(np.linalg.norm(axis))
        if size == 0.0:                                        # a prismatic joint: no turn
            continue
        norm_w = float(np.linalg.norm(w))
        if norm_w < 1e-12 or (float(np.linalg.norm(np.cross(w, axis)))
                              <= 1e-12 * norm_w * size):
            w = w + axis * angle                               # turns about the same axis add
            continue
        pieces = min(MAX_LIFT_PIECES, max(1, math.ceil(abs(angle) * size / (math.pi / 4))))
        for i in range(1, pieces + 1):
            w = _lift(before.rotation @ pin.exp3(s[3:, 0] * angle * i / pieces), w)
    return _lift((data.oMi[fm.tip_joint] * fm.tip_placement).rotation, w)


def _planar_sum(fm: ChainModel, q: np.ndarray) -> np.ndarray | None:
    """Σ_k ω_k q_k over the tip's chain (rad) when it is planar, else None.

    Planar: one angle per joint (no mimic), every angular column ω_k of the tip's world Jacobian
    parallel to one axis, and the tip joint's rotation exp(Σ_k ω_k q_k) to round-off (no
    rotated clamp or joint placement off that axis). Needs the joint Jacobians at ``q``.
    """
    model, data = fm.model, fm.data
    if fm.mimic is not None or model.nq != model.nv:
        return None
    jac = pin.getJointJacobian(model, data, fm.tip_joint, pin.ReferenceFrame.WORLD)
    omega = np.asarray(jac, dtype=float).reshape(6, model.nv)[3:]
    squares = np.einsum("ij,ij->j", omega, omega)
    k = int(np.argmax(squares)) if squares.size else 0
    if squares.size == 0 or squares[k] == 0.0:
        w, axis, angle = np.zeros(3), np.zeros(3), 0.0
    else:
        axis = omega[:, k] / math.sqrt(squares[k])
        along = axis @ omega
        if np.any(squares - along * along > 1e-24 * squares):    # |a × ω_k| > 1e-12 |ω_k|
            return None
        angle = float(along @ q)
        w = axis * angle
    # exp(w) by Rodrigues: I + sin θ [a]× + (1 − cos θ) [a]×²
    cross = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]],
                      [-axis[1], axis[0], 0.0]])
    expected = np.eye(3) + math.sin(angle) * cross + (1.0 - math.cos(angle)) * (cross @ cross)
    if np.abs(data.oMi[fm.tip_joint].rotation - expected).max() > 1e-9:
        return None
    return w
