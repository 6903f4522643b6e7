"""FlexModel: a loaded flexible chain with every analysis as a method (SI units).

:func:`load` reads a flexchain URDF, :func:`build` generates one from a spec; both return a
:class:`FlexModel`, which is the :class:`~flexchain.model.core.ChainModel` (kinematics,
dynamics, energy) with the statics, modes, linear models, simulation and the viewer of the
layers above it as methods.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from flexchain.analysis import actuation as actuation_mod
from flexchain.analysis import linearize as linearize_mod
from flexchain.analysis import modes as modes_mod
from flexchain.analysis import simulate as simulate_mod
from flexchain.analysis import statics
from flexchain.chain.memory import check_spec_fits
from flexchain.deprecation import positional_keywords, removed_keywords, withdrawn_keywords
from flexchain.io.urdf_read import read_urdf
from flexchain.io.urdf_write import urdf_string
from flexchain.model import dynamics
from flexchain.model.core import ChainModel
from flexchain.model.mimic import check_mode
from flexchain.threads import single_threaded_blas
from flexchain.validation import boolean, finite_array, gravity_vector, positive_int

if TYPE_CHECKING:  # pragma: no cover
    from flexchain.analysis.linearize import LinearModel
    from flexchain.analysis.modes import Modes
    from flexchain.analysis.statics import StaticResult
    from flexchain.analysis.trajectory import Trajectory
    from flexchain.description.actuator import PD
    from flexchain.description.arm import Arm
    from flexchain.description.link import FlexibleLink
    from flexchain.limits import Limits
    from flexchain.view.viewer import Viewer

__all__ = ["FlexModel", "load", "build"]


def load(source: str | os.PathLike[str], *, tip_frame: str | None = None,
         max_memory: int | None = None, mimic: str = "follow",
         limits: Limits | None = None, gravity: Sequence[float] | None = None) -> FlexModel:
    """Load a flexchain URDF (a path, or the XML text itself) as a :class:`FlexModel`.

    Parameters
    ----------
    source : str or os.PathLike
        Path to a URDF file, or a string holding the XML.
    tip_frame : str, optional
        Frame that tip loads act on; default: the one recorded in the flexchain metadata, else
        the only leaf link.
    max_memory : int, optional
        Memory budget for Pinocchio's ``Data`` in bytes (default: 90 % of what is available).
    mimic : {"follow", "independent"}
        ``<mimic>`` joints: honoured (default; a mimicking joint has no coordinate of its own
        and follows q = multiplier·q_mimicked + offset), or loaded as independent coordinates
        (with a :class:`~flexchain.errors.MimicJointWarning`). See :mod:`flexchain.model.mimic`.
    limits : Limits, optional
        Work limits (:class:`flexchain.limits.Limits`); ``max_input_bytes`` caps the URDF's
        size, bytes (default 32 MiB), checked before the file is read.
    gravity : sequence of 3 float, optional
        Gravity acceleration (gx, gy, gz) in the base frame, m/s², default (0, 0, −9.80665): a
        base on a wall or a ceiling, or another g (a URDF holds no gravity).

    Returns
    -------
    FlexModel

    Raises
    ------
    URDFError
        A file or text larger than ``limits.max_input_bytes``, an empty file, no link,
        malformed or hostile XML, no springs, unsupported joints, unknown tip frame, a mimic
        relation that cannot be honoured (a spring on a mimicking or mimicked joint).
    ModelTooLargeError
        ``Data`` would not fit in memory (it grows as nv³); raised before anything is allocated.

    Warns
    -----
    MimicJointWarning
        With ``mimic="independent"``, when the URDF has ``<mimic>`` joints (named in it).
    """
    mode, g = check_mode(mimic), None if gravity is None else gravity_vector(gravity)
    return FlexModel(read_urdf(source, max_memory, limits=limits), tip_frame=tip_frame,
                     max_memory=max_memory, mimic=mode, gravity=g)


def build(link: FlexibleLink | Arm, *, max_memory: int | None = None,
          gravity: Sequence[float] | None = None) -> FlexModel:
    """Generate the URDF of ``link`` in memory and load it, with the spec's gravity and
    actuators, which a URDF does not hold (``load(urdf_string(link, gazebo=False))`` otherwise).

    Parameters
    ----------
    link : FlexibleLink or Arm
        The spec (SI units).
    max_memory : int, optional
        Memory budget for Pinocchio's ``Data``, bytes.
    gravity : sequence of 3 float, optional
        Gravity (gx, gy, gz) in the base frame, m/s²; default the spec's, else (0, 0, −9.80665).

    Raises
    ------
    SpecError
        ``link`` is not a FlexibleLink or an Arm (the message says how to read a TOML spec or a
        URDF instead).
    ModelTooLargeError
        Before anything is rendered, when ``Data`` would not fit; the message names the largest
        segment count per flexible link that fits (:func:`flexchain.chain.memory.max_segments`).
    """
    from flexchain.description.arm import Arm
    from flexchain.description.link import FlexibleLink
    from flexchain.errors import SpecError

    if not isinstance(link, (FlexibleLink, Arm)):
        valid = "a flexchain.FlexibleLink or flexchain.Arm"
        if isinstance(link, (str, os.PathLike)):
            toml = str(os.fspath(link)).lower().endswith(".toml")
            valid += (" (a TOML spec file is read by flexchain.io.spec.load_spec: "
                      "fc.build(load_spec(path)))" if toml
                      else " (a URDF file or text is loaded by fc.load)")
        shown = link if not isinstance(link, str) or len(link) <= 80 else link[:77] + "..."
        raise SpecError("link", shown, valid)
    check_spec_fits(link, max_memory)  # before rendering a URDF that could not be loaded
    g = gravity_vector(gravity) if gravity is not None else link.gravity
    model = load(urdf_string(link, gazebo=False), max_memory=max_memory, gravity=g)
    model.actuators = link.actuators           # checked against the model's driven joints
    return model


class FlexModel(ChainModel):
    """A flexible chain with its analyses: statics, modes, linear models, simulation, viewer.

    Build one with :func:`load` or :func:`build`. All quantities are SI: positions m, angles rad,
    forces N, moments N·m, stiffness N·m/rad, damping N·m·s/rad; the world frame and
    :attr:`gravity` are :class:`~flexchain.model.core.ChainModel`'s, and its kinematics, dynamics
    and energy.
    """

    # -- vibration --------------------------------------------------------------------------------
    @positional_keywords("gravity")
    @single_threaded_blas()
    def modes(self, count: int | None = None, about: Any = None, actuated: str = "locked", *,
              gravity: bool | None = None) -> Modes:
        """Natural modes about an operating point: frequencies, shapes, centreline displacements
        and modal masses (SI units).

        Parameters
        ----------
        count : int, optional
            Number of modes, the lowest first (all when omitted); at most :attr:`nv` (a larger
            count raises :class:`~flexchain.errors.SpecError`).
        about : None, StaticResult or array_like
            The operating point. ``None``: the spring reference configuration, springs only (no
            gravity, no load). A :class:`~flexchain.analysis.statics.StaticResult`: its
            configuration with the gravity and the tip load it was solved for (not a follower
            load). An array: that configuration, rad, with gravity unless ``gravity=False``.
        actuated : {"locked", "free"}
            Hold the actuated joints (a driven hub) still, or let them move.
        gravity : bool, optional
            Override whether the gravity stiffness ∂g/∂q (N·m/rad) is included; default as
            ``about`` says.

        Returns
        -------
        Modes
            Angular frequencies (rad/s), shapes, centreline displacements (m) and modal masses
            (kg) of the modes, lowest first. A model with no coordinate that moves (no elastic
            joint, with the actuated joints locked) has no mode: every array is empty and
            ``critical_time_step`` is inf.

        Raises
        ------
        UnstableConfigurationError
            The tangent stiffness is not positive: ``about`` is not a stable equilibrium.
        SingularInertiaError
            A coordinate that moves carries no inertia, or one too small against its stiffness
            to compute with (ω² = K/M not a finite double, e.g. a density of 1e-300 kg/m³).
        FlexchainError
            ``about`` is a follower-load equilibrium (its tangent stiffness is not symmetric).
        """
        count, gravity = self._mode_args(count, gravity)
        with self.gravity_scope():
            return modes_mod.modes(self, count, about, actuated, gravity)  # type: ignore[arg-type]

    @positional_keywords("gravity")
    @single_threaded_blas()
    def natural_frequencies(self, count: int | None = None, about: Any = None,
                            actuated: str = "locked", *,
                            gravity: bool | None = None) -> np.ndarray:
        """Natural frequencies in Hz, increasing (empty without a coordinate that moves); the
        parameters and the errors are those of :meth:`modes`."""
        count, gravity = self._mode_args(count, gravity)
        with self.gravity_scope():
            return modes_mod.natural_frequencies(
                self, count, about, actuated, gravity)  # type: ignore[arg-type]

    def _mode_args(self, count: Any, gravity: Any) -> tuple[int | None, bool | None]:
        if count is not None:
            count = positive_int("count", count, self.nv)
        return count, None if gravity is None else boolean("gravity", gravity)

    @positional_keywords("gravity")
    @single_threaded_blas()
    def critical_time_step(self, about: Any = None, *, gravity: bool | None = None) -> float:
        """Largest stable step of the explicit integrator about ``about``, s.

        2/ω_max for an undamped chain; with damping, min over the modes of 2(√(1 + ζₙ²) − ζₙ)/ωₙ
        (stiffness-proportional damping makes the fast modes overdamped, which lowers the limit).
        The actuated joints are left free, as they are in a simulation; ``about`` and
        ``gravity`` are those of :meth:`modes`.
        """
        gravity = None if gravity is None else boolean("gravity", gravity)
        with self.gravity_scope():
            return modes_mod.critical_time_step(self, about, gravity)

    @withdrawn_keywords(**simulate_mod.REMOVED_OPTIONS)
    @positional_keywords("tip_wrench", "integrator")
    @single_threaded_blas()
    def simulate(self, duration: float, dt: float | None = None, q0: Any = None, v0: Any = None,
                 torque: Any = None, *, tip_force: Any = None, tip_moment: Any = None,
                 integrator: str = simulate_mod.DEFAULT_INTEGRATOR, gravity: bool = True,
                 follower: bool = False,
                 progress: bool | None = None, record_every: int | None = None,
                 rtol: float | None = None, atol: float | None = None,
                 rho_inf: float | None = None, newton_tol: float = simulate_mod.NEWTON_TOL,
                 max_newton: int = simulate_mod.MAX_NEWTON, breakpoints: Any = None,
                 energy_tol: float | None = simulate_mod.ENERGY_TOL, tip_wrench: Any = None,
                 limits: Limits | None = None, actuators: Any = None,
                 rough_start: str = "raise") -> Trajectory:
        """Simulate the motion for ``duration`` seconds.

        The integrators are described in :mod:`flexchain.analysis.simulate`.

        Parameters
        ----------
        duration : float
            Simulated time, s.
        dt : float, optional
            Step, s, shortened so that a whole number of steps ends at ``duration``; with
            ``rtol`` and for ``"radau"``/``"bdf"`` the output interval. Default: the first
            flexible period (actuated joints free, as the run moves them) over 60, for
            ``"sdirk"`` over more in a run of many periods so that the first mode loses at most
            0.5 % of its amplitude (:func:`flexchain.analysis.sdirk.steps_per_period`); half the
            critical step 2/ω_max for ``"explicit"``. Without an elastic joint (no natural
            period) 1/60 s (``simulate.RIGID_PERIOD`` / 60), for ``"explicit"`` with dampers
            at most 2π/60 of their fastest time constant 1/λ_max(M⁻¹D); a model with no joint
            is not integrated (its empty state is recorded on the same time grid).
        q0, v0 : array_like, optional
            Initial angles (rad, default the reference shape; every elastic joint within π of its
            spring reference) and velocities (rad/s, default 0).
        torque : array_like, float or callable, optional
            Applied torques, N·m: a vector of nv joint torques, or the actuated joints' torque(s)
            (a float for a single driven hub), or a function ``torque(t, q, v)`` returning either.
            The implicit integrators sample it once per step and hold it (when each calls it:
            :mod:`flexchain.analysis.simulate`): a feedback law in it is explicit, and stiff
            gains make the run unstable; close the loop with ``actuators`` instead. Pulses and
            switches: :class:`flexchain.analysis.Pulse`, :class:`~flexchain.analysis.Schedule`
            (also for ``tip_force``, ``tip_moment``), whose switch times the steps fall on.
        tip_force : array_like or callable, optional
            Force at the tip point, N: (fx, fy, fz) in world axes (a dead load), or in the tip
            frame's axes with ``follower``; or a function ``tip_force(t, q, v)`` returning it
            (sampled and held like ``torque``).
        tip_moment : array_like or callable, optional
            Moment at the tip, N·m: (mx, my, mz) in the same axes, or a function
            ``tip_moment(t, q, v)`` returning it.
        integrator : {"sdirk", "implicit", "newmark", "explicit", "radau", "bdf"}
            Default ``"sdirk"`` (L-stable, third order); ``"implicit"`` is generalized-α (second
            order, ``rho_inf``). See :mod:`flexchain.analysis.simulate`.
        gravity : bool
            Include the model's :attr:`gravity`, m/s².
        follower : bool
            The tip load is fixed in the tip frame and turns with it.
        progress : bool, optional
            Show a progress bar (tqdm); default: only for runs longer than a second.
        record_every : int, optional
            Keep every k-th step or output sample (default: all, or fewer to keep at most 20 000).
        rtol, atol : float, optional
            Error control. ``"implicit"``/``"newmark"``/``"sdirk"``: given ``rtol``, the steps are
            chosen so that the local error estimate of q, filtered through the step's effective
            mass (the unresolved stiff modes drop out), stays below ``LOCAL_SAFETY`` × rtol × S
            + atol (rad) separately for the rigid (actuated) and the elastic joints, S each
            part's largest mass-weighted size of q − q_ref and q − q0 met so far, so that a
            deflection is controlled under a large rigid swing; with ``"sdirk"`` the tolerance is
            also scaled by min(1, 200·h/duration) (error per unit step: a long vibration's
            errors add up to about the run's tolerance), the steps are at most the default
            fixed step (whose first-mode amplitude loss over the run a local error estimate
            does not see), and a rough start's first step is taken as it is. Without ``rtol``
            the step is fixed. What it gives, per case and N: benchmarks/vibration_grid.md.
            ``"radau"``/``"bdf"``: solve_ivp's (default rtol 1e-8). atol: rtol × 1e-3 rad.
        rho_inf : float, optional
            Spectral radius at infinite frequency of the generalized-α step, in [0, 1]
            (``"implicit"``: default :data:`~flexchain.analysis.simulate.DEFAULT_RHO_INF`;
            ``"newmark"``: default 1).
        newton_tol, max_newton : float, int
            Convergence of the implicit step: the estimated error of qₙ₊₁ below ``newton_tol`` rad,
            in at most ``max_newton`` iterations of each kind (else the step is cut). Implicit
            integrators only: a value other than the default with ``"explicit"``, ``"radau"`` or
            ``"bdf"`` is refused (SpecError), as is ``energy_tol``'s.
        breakpoints : array_like, optional
            Times, s, at which the inputs jump (a bang-bang torque's switching times). With ``rtol``
            (error-controlled implicit steps only) the steps end exactly on them, so that the held
            inputs switch between steps with their exact impulse. Without them the error control
            finds a jump of ``torque``, ``tip_force`` or ``tip_moment`` inside a trial step (the
            held value against the inputs just inside both ends of the step: two extra calls of each
            input function per trial step, three for ``rho_inf`` < 0.11), locates it by bisection on
            the inputs alone and ends the step on it, at the cost of one extra trial step per jump
            (``info.jumps``); measured on a bang-bang hub slew (N = 10 and 50), the same steps and
            error as with the breakpoints given. A jump whose missed impulse is below 1 % of the
            local tolerance's worth (``JUMP_TRIGGER``), or within 1e-3 of a step of its ends, is
            left inside the step. Breakpoints remain useful for an input that jumps back within one
            step (an impulse too short for the samples at the step's ends to see).
        energy_tol : float or None
            Energy check of the implicit steps (:mod:`flexchain.analysis.energy_guard`): a converged
            step whose total energy (kinetic + elastic + gravity) rises by more than ``energy_tol``
            + 2 × the scheme's own step-to-step swing (``linear_gain``) times the motion's energy
            (the largest kinetic + elastic energy so far) beyond the work of the inputs, or whose
            energy balance since the start (E − E₀ − W) exceeds ``energy_tol`` + the scheme's own
            cumulative swing times it, is refused and cut like a step that did not converge (counted
            in ``info.energy_cuts``). Default 1e-3; None switches the check off.
        tip_wrench : array_like or callable, optional
            Deprecated: the tip load as one 6-vector (N, N·m) or a function returning one; pass
            ``tip_force=w[:3], tip_moment=w[3:]`` instead.
        actuators : sequence of flexchain.PD, optional
            PD position actuators on driven joints (default: the model's :attr:`actuators`;
            ``()`` for none), τ = clip(kp (q* − q) + kd (v* − v) + τ_ff, ±τ_max) N·m, added to
            ``torque``. The implicit integrators solve them inside the step, like the springs
            (kp, kd in the effective mass and the tangent, set points at the step's end or at
            each SDIRK stage's time; a saturated one is a constant torque), so stiff gains set
            no step limit;
            ``"radau"``/``"bdf"`` include them in the Jacobian; ``"explicit"`` samples them at
            each step's start. An elastic joint or an unknown name is refused (SpecError).
        rough_start : {"raise", "remove"}
            Implicit integrators, a start that puts over 10 % of its vibration energy (about
            the static equilibrium under the forces at t = 0) into modes of under 10 steps per
            period (a joint turned by hand, a random start): their ringing, which the steps
            remove, also pushes the modes below through the chain's nonlinear terms. Where
            that push is estimated above 2 % of their motion
            (:func:`flexchain.analysis.excitation.coupling`), ``"raise"`` refuses the run
            (SimulationError, with what to change) and ``"remove"`` runs it without the
            ringing, warned; below it, both run and warn.
        limits : Limits, optional
            The work the run may cost (:class:`flexchain.limits.Limits`; default
            :data:`~flexchain.limits.DEFAULT_LIMITS`). Before the run (SpecError): ``dt`` at
            least ``min_dt`` s and ``min_dt_per_period`` × the shortest natural period of the
            springs about ``q0``, large enough that t + dt differs from t at ``duration``, and at
            most ``max_steps`` steps (output samples with ``rtol`` or ``"radau"``/``"bdf"``) of
            it over ``duration``, the default ``dt`` included; ``rtol`` at least ``min_rtol``.
            While it runs (SimulationError with the trajectory so far): at most ``max_steps``
            steps taken, rejected and cut ones included (evaluations of the equations of motion
            for ``"radau"``/``"bdf"``), and ``max_wall_time`` s.

        Returns
        -------
        Trajectory
            ``info`` (:class:`~flexchain.analysis.trajectory.StepStatistics`) holds the steps taken
            (and rejected, with ``rtol``), the iterations (ABA calls), Newton iterations, fallbacks
            to Newton and step cuts of the implicit integrators, the cuts the energy check caused
            (``energy_cuts``) and the largest energy gain of an accepted step over the motion's
            energy (``energy_gain_max``), the largest energy balance since the start over it
            (``energy_balance_max``; both NaN with ``energy_tol=None``) and how many of the energy
            cuts the bound on that balance made (``energy_balance_cuts``); with ``rtol``, the jumps
            of the inputs found inside trial steps and ended on (``jumps``, see ``breakpoints``),
            and the tolerance the steps were controlled to (``rtol``). ``warnings`` keeps the
            run's accuracy warnings (``trusted`` is False when there is one). A run at the
            default step that removed over 2.5 % of the motion's energy beyond the dampers'
            (a soft strip released straight) is redone with error-controlled steps at
            ``rtol=1e-3``, unless an input is a function (a callback is called once over time).

        Raises
        ------
        SpecError
            A bad option, an option the integrator does not take, ``horizon`` or ``motion``
            (removed in this release: error-controlled steps take ``rtol`` alone), an initial
            elastic joint angle more than π from its reference (the model cannot represent it),
            or a step, a step count or an ``rtol`` beyond ``limits``.
        SingularInertiaError
            A coordinate carries no inertia, or one too small against its stiffness to compute
            with (ω² = K/M not a finite double).
        InputShapeError
            ``q0``, ``v0``, ``torque``, ``tip_force`` or ``tip_moment`` (or what their functions
            return) of the wrong shape, or not finite.
        SimulationError
            The state became non-finite, a joint bent past π, the energy ran away, an implicit
            step did not converge even cut small, the run crossed ``limits.max_steps`` or
            ``limits.max_wall_time``, or a plain input function jumped inside a step by more
            than half the impulse it gave over the run (a hammer blow shorter than the step);
            the partial trajectory is attached. Before the run (no trajectory): a rough start
            (``rough_start``).

        Warns
        -----
        AccuracyWarning
            Also kept in ``warnings``; ``simplefilter("error", AccuracyWarning)`` raises them.
        UnresolvedModeWarning
            Implicit integrators: a given ``dt`` under 10 steps per first flexible period; a
            rough start that runs (``rough_start``); steps that removed over 2.5 % of the
            motion's energy in the run's second half beyond the dampers'
            (``info.energy_removed``). Each says what to change.
        InputSwitchWarning
            A plain input function that jumps inside a fixed step.
        """
        gravity, follower = boolean("gravity", gravity), boolean("follower", follower)
        q0 = None if q0 is None else finite_array("q0", q0, (self.nv,), "rad")
        v0 = None if v0 is None else finite_array("v0", v0, (self.nv,), "rad/s")
        # a coordinate without inertia is refused here, naming it, not as a step that failed
        m = self.algorithms.crba(self.model, self.data, self.neutral() if q0 is None else q0)
        dynamics.check_inertia(np.triu(m) + np.triu(m, 1).T, self.joint_names)
        with self.gravity_scope():
            return simulate_mod.simulate(self, duration, dt, q0, v0, torque,
                                         tip_force=tip_force, tip_moment=tip_moment,
                                         integrator=integrator, gravity=gravity,
                                         follower=follower,
                                         progress=progress, record_every=record_every,
                                         rtol=rtol, atol=atol, rho_inf=rho_inf,
                                         newton_tol=newton_tol, max_newton=max_newton,
                                         breakpoints=breakpoints, energy_tol=energy_tol,
                                         tip_wrench=tip_wrench, limits=limits,
                                         actuators=self.actuators if actuators is None
                                         else actuators, rough_start=rough_start)

    @property
    def actuators(self) -> tuple[PD, ...]:
        """The model's PD actuators (:class:`flexchain.PD`), which :meth:`simulate` and
        :func:`flexchain.to_mjcf` use; assign a sequence of them (checked: driven joints)."""
        return getattr(self, "_actuators", ())

    @actuators.setter
    def actuators(self, value: Any) -> None:
        self._actuators = actuation_mod.check_actuators(self, value)

    @positional_keywords("open")
    def view(self, q: Any = None, *, open: bool = False, zmq_url: str | None = None,
             ghost: bool = False, reference: str | None = None,
             tip_force: Sequence[float] | None = None, gravity: bool | None = None,
             color_by: str | None = None,
             package_dirs: Sequence[str] | None = None) -> Viewer:
        """Show the arm at ``q`` (rad) in a meshcat browser view; returns the :class:`Viewer`.

        ``ghost``, ``reference``, ``tip_force`` (N), ``gravity`` and ``color_by`` are those of
        :meth:`flexchain.view.viewer.Viewer.display`; ``zmq_url`` reuses a running meshcat server
        and ``package_dirs`` says where a robot's ``package://`` meshes are. The viewer prints
        its URL; close it (or let it go) to stop a server it started.
        """
        from flexchain.view.viewer import Viewer

        viewer = Viewer(self, zmq_url=zmq_url, open=open, package_dirs=package_dirs)
        viewer.display(q, ghost=ghost, reference=reference, tip_force=tip_force, gravity=gravity,
                       color_by=color_by)
        return viewer

    @single_threaded_blas()
    def linearize(self, about: Any = None, inputs: Sequence[str] | None = None,
                  outputs: Sequence[str] | None = None, *, actuated: str | None = None,
                  gravity: bool | None = None) -> LinearModel:
        """Continuous linear state-space model (A, B, C, D) about an operating point (SI units).

        The parameters (inputs: hub torque, tip forces and moments; outputs: tip displacements,
        rotations, hub angle) and the result are documented in
        :func:`flexchain.analysis.linearize.linearize`, which this calls without its ``fm``.
        """
        gravity = None if gravity is None else boolean("gravity", gravity)
        with self.gravity_scope():
            return linearize_mod.linearize(self, about, inputs, outputs, actuated=actuated,
                                           gravity=gravity)

    # -- statics --------------------------------------------------------------------------------
    @positional_keywords("gravity", "follower")
    @removed_keywords(**statics.DEPRECATED_OPTIONS)
    @single_threaded_blas()
    def static_equilibrium(self, tip_force: Sequence[float] = (0.0, 0.0, 0.0),
                           tip_moment: Sequence[float] = (0.0, 0.0, 0.0), *,
                           gravity: bool = True, follower: bool = False, q0: Any = None,
                           method: str = "continuation", rtol: float = 1e-10, atol: float = 0.0,
                           max_iterations: int = 2000, max_rotation_step: float = 0.5,
                           allow_unstable: bool = False, max_step_iterations: int | None = None,
                           min_load_step: float | None = None,
                           energy_tol: float | None = None,
                           limits: Limits | None = None) -> StaticResult:
        """Static equilibrium under a tip load (force N, moment N·m) and/or gravity.

        The parameters (``limits``: the work allowed, :class:`flexchain.limits.Limits`), the
        result and the errors are documented in :func:`flexchain.analysis.statics.solve`, which
        this calls without its ``fm``.
        """
        gravity, follower = boolean("gravity", gravity), boolean("follower", follower)
        with self.gravity_scope():
            return statics.solve(self, tip_force, tip_moment, gravity=gravity, follower=follower,
                                 q0=q0, method=method, rtol=rtol, atol=atol,
                                 max_iterations=max_iterations,
                                 max_step_iterations=max_step_iterations,
                                 max_rotation_step=max_rotation_step,
                                 min_load_step=min_load_step, energy_tol=energy_tol,
                                 allow_unstable=allow_unstable, limits=limits)
