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

from flexchain.analysis import linearize as linearize_mod
from flexchain.analysis import modes as modes_mod
from flexchain.analysis import simulate as simulate_mod
from flexchain.analysis import statics
from flexchain.chain.memory import check_simulation_fits, check_spec_fits
from flexchain.deprecation import positional_keywords
from flexchain.io.urdf_read import read_urdf
from flexchain.io.urdf_write import urdf_string
from flexchain.model import dynamics
from flexchain.model.core import ChainModel
from flexchain.model.mimic import check_mode
from flexchain.validation import boolean, finite_array, positive, positive_int

if TYPE_CHECKING:  # pragma: no cover
    from flexchain.analysis.linearize import LinearModel
    from flexchain.analysis.modes import Modes
    from flexchain.analysis.statics import StaticResult
    from flexchain.analysis.trajectory import Trajectory
    from flexchain.description.arm import Arm
    from flexchain.description.link import FlexibleLink
    from flexchain.view.viewer import Viewer

__all__ = ["FlexModel", "load", "build"]


def load(source: str | os.PathLike[str], *, tip_frame: str | None = None,
         max_memory: int | None = None, mimic: str = "follow") -> FlexModel:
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
        (with a :class:`~flexchain.MimicJointWarning`). See :mod:`flexchain.model.mimic`.

    Returns
    -------
    FlexModel

    Raises
    ------
    URDFError
        Malformed or hostile XML, no springs, unsupported joints, unknown tip frame, a mimic
        relation that cannot be honoured (a spring on a mimicking or mimicked joint).
    ModelTooLargeError
        ``Data`` would not fit in memory (it grows as nv³); raised before anything is allocated.

    Warns
    -----
    MimicJointWarning
        With ``mimic="independent"``, when the URDF has ``<mimic>`` joints (named in it).
    """
    mode = check_mode(mimic)
    return FlexModel(read_urdf(source, max_memory), tip_frame=tip_frame, max_memory=max_memory,
                     mimic=mode)


def build(link: FlexibleLink | Arm, *, max_memory: int | None = None) -> FlexModel:
    """Generate the URDF of ``link`` in memory and load it (same as ``load(urdf_string(link))``).

    Parameters
    ----------
    link : FlexibleLink or Arm
        The spec (SI units).
    max_memory : int, optional
        Memory budget for Pinocchio's ``Data``, bytes.

    Raises
    ------
    ModelTooLargeError
        Before anything is rendered, when ``Data`` would not fit; the message names the largest
        segment count per flexible link that fits (:func:`flexchain.chain.memory.max_segments`).
    """
    check_spec_fits(link, max_memory)  # before rendering a URDF that could not be loaded
    return load(urdf_string(link), max_memory=max_memory)


class FlexModel(ChainModel):
    """A flexible chain with its analyses: statics, modes, linear models, simulation, viewer.

    Build one with :func:`load` or :func:`build`. All quantities are SI: positions m, angles rad,
    forces N, moments N·m, stiffness N·m/rad, damping N·m·s/rad. The world frame has x along the
    undeformed beam, z up and gravity (0, 0, −9.80665) m/s². Kinematics, dynamics and energy
    are those of :class:`~flexchain.model.core.ChainModel`.
    """

    # -- vibration --------------------------------------------------------------------------------
    @positional_keywords("gravity")
    def modes(self, count: int | None = None, about: Any = None, actuated: str = "locked", *,
              gravity: bool | None = None) -> Modes:
        """Natural modes: frequencies (Hz), shapes, centreline displacements, modal masses (kg).

        Parameters
        ----------
        count : int, optional
            Number of modes (all when omitted); at most :attr:`nv` (a larger count raises
            :class:`~flexchain.errors.SpecError`).
        about : None, StaticResult or array_like
            Linearize about the unloaded reference (``None``, springs only), a static
            equilibrium (with its gravity and load stiffness) or a configuration (rad, with
            gravity unless ``gravity=False``).
        actuated : {"locked", "free"}
            Hold the actuated joints (a driven hub) still, or leave them free.
        gravity : bool, optional
            Override whether the gravity stiffness is included.
        """
        count, gravity = self._mode_args(count, gravity)
        with self.gravity_scope():
            return modes_mod.modes(self, count, about, actuated, gravity)  # type: ignore[arg-type]

    @positional_keywords("gravity")
    def natural_frequencies(self, count: int | None = None, about: Any = None,
                            actuated: str = "locked", *,
                            gravity: bool | None = None) -> np.ndarray:
        """Natural frequencies in Hz, increasing (see :meth:`modes`)."""
        count, gravity = self._mode_args(count, gravity)
        with self.gravity_scope():
            return modes_mod.natural_frequencies(
                self, count, about, actuated, gravity)  # type: ignore[arg-type]

    def _mode_args(self, count: Any, gravity: Any) -> tuple[int | None, bool | None]:
        if count is not None:
            count = positive_int("count", count, self.nv)
        return count, None if gravity is None else boolean("gravity", gravity)

    @positional_keywords("gravity")
    def critical_time_step(self, about: Any = None, *, gravity: bool | None = None) -> float:
        """Largest stable step of an explicit integrator, 2/ω_max, s."""
        gravity = None if gravity is None else boolean("gravity", gravity)
        with self.gravity_scope():
            return modes_mod.critical_time_step(self, about, gravity)

    def simulate(self, duration: float, dt: float | None = None, q0: Any = None, v0: Any = None,
                 torque: Any = None, tip_wrench: Any = None, integrator: str = "implicit", *,
                 gravity: bool = True, follower: bool = False, progress: bool | None = None,
                 record_every: int | None = None, rtol: float | None = None,
                 atol: float | None = None, rho_inf: float | None = None,
                 newton_tol: float = 1e-10, max_newton: int = 20,
                 breakpoints: Any = None,
                 energy_tol: float | None = simulate_mod.ENERGY_TOL,
                 horizon: bool = False, motion: Any = None) -> Trajectory:
        """Simulate the motion for ``duration`` s (see :func:`flexchain.analysis.simulate.simulate`).

        Parameters
        ----------
        duration : float
            Simulated time, s.
        dt : float, optional
            Step, s (default from the model: see :func:`flexchain.analysis.simulate.simulate`).
        q0, v0 : array_like, optional
            Initial angles (rad) and velocities (rad/s).
        torque : array_like, float or callable, optional
            Joint or hub torques, N·m, or ``torque(t, q, v)``.
        tip_wrench : array_like or callable, optional
            Tip (force N, moment N·m), or ``tip_wrench(t, q, v)``.
        integrator : {"implicit", "newmark", "explicit", "radau", "bdf"}
            Integration scheme.
        gravity : bool
            Include gravity (0, 0, −9.80665) m/s².
        follower : bool
            The tip wrench turns with the tip.
        progress : bool, optional
            Show a progress bar; default only for runs longer than a second.
        record_every : int, optional
            Keep every k-th step.
        rtol, atol : float, optional
            Error control: the step of ``"implicit"``/``"newmark"`` is chosen from them when
            ``rtol`` is given (``dt`` is then the output interval); solve_ivp's tolerances for
            ``"radau"``/``"bdf"`` (atol in rad, rad/s).
        rho_inf : float, optional
            Spectral radius at infinite frequency of the generalized-α step, in [0, 1].
        newton_tol, max_newton : float, int
            Convergence of the implicit step (rad; iterations).
        breakpoints : sequence of float, optional
            Times (s) where the inputs jump; see :func:`flexchain.analysis.simulate.simulate`.
        energy_tol : float or None
            Largest energy gain of an implicit step beyond the inputs' work, as a fraction of
            the motion's energy (None: no check); see :func:`flexchain.analysis.simulate.simulate`.
        horizon : bool
            With ``rtol`` (implicit integrators only): loosen the local tolerance over the run,
            × w(t/T) from 1 at the start to 8 from 0.95 T on, for a lower RMS error over one run
            of sustained vibration at the price of a looser end state (up to ~4×) and a result
            on [0, T] that depends on T; default False. See :func:`flexchain.analysis.simulate.simulate`.
        motion : array_like, optional
            With ``rtol`` (implicit integrators only): a configuration change the run is
            expected to reach (rad per joint, nv entries); the tolerance is relative to at least
            its size from the first step. See :func:`flexchain.analysis.simulate.simulate`.
        """
        gravity, follower = boolean("gravity", gravity), boolean("follower", follower)
        if dt is not None and integrator in simulate_mod.INTEGRATORS:
            # refuse, before allocating, a step whose samples would not fit in memory
            check_simulation_fits(self.nv, positive("duration", duration), positive("dt", dt),
                                  integrator, record_every if isinstance(record_every, int)
                                  and not isinstance(record_every, bool) and record_every > 0
                                  else None, simulate_mod.MAX_SAMPLES)
        q0 = None if q0 is None else finite_array("q0", q0, (self.nv,), "rad")
        v0 = None if v0 is None else finite_array("v0", v0, (self.nv,), "rad/s")
        # a coordinate without inertia is refused here, naming it, not as a step that failed
        m = self.algorithms.crba(self.model, self.data, self.neutral() if q0 is None else q0)
        dynamics.check_inertia(np.triu(m) + np.triu(m, 1).T, self.joint_names)
        with self.gravity_scope():
            return simulate_mod.simulate(self, duration, dt, q0, v0, torque, tip_wrench,
                                         integrator, gravity=gravity, follower=follower,
                                         progress=progress, record_every=record_every,
                                         rtol=rtol, atol=atol, rho_inf=rho_inf,
                                         newton_tol=newton_tol, max_newton=max_newton,
                                         breakpoints=breakpoints, energy_tol=energy_tol,
                                         horizon=horizon, motion=motion)

    @positional_keywords("open")
    def view(self, q: Any = None, *, open: bool = False, zmq_url: str | None = None,
             ghost: bool = False, reference: str | None = None,
             tip_force: Sequence[float] | None = None, gravity: bool | None = None,
             color_by: str | None = None,
             package_dirs: Sequence[str] | None = None) -> Viewer:
        """Show the arm at ``q`` (rad) in a meshcat browser view; returns the :class:`Viewer`.

        ``ghost``, ``reference``, ``tip_force`` (N), ``gravity`` and ``color_by`` are those of
        :meth:`flexchain.view.viewer.Viewer.display`; ``zmq_url`` reuses a running meshcat server and
        ``package_dirs`` says where a robot's ``package://`` meshes are. The viewer prints its
        URL; close it (or let it go) to stop a server it started.
        """
        from flexchain.view.viewer import Viewer

        viewer = Viewer(self, zmq_url=zmq_url, open=open, package_dirs=package_dirs)
        viewer.display(q, ghost=ghost, reference=reference, tip_force=tip_force, gravity=gravity,
                       color_by=color_by)
        return viewer

    def linearize(self, about: Any = None, inputs: Sequence[str] | None = None,
                  outputs: Sequence[str] | None = None, *, actuated: str | None = None,
                  gravity: bool | None = None) -> LinearModel:
        """Continuous linear state-space model (A, B, C, D) about an operating point.

        See :func:`flexchain.analysis.linearize.linearize`: inputs hub torque (N·m) and/or tip forces
        (N) and moments (N·m); outputs tip displacements (m), small rotations (rad), hub angle;
        ``actuated`` ("free" or "locked") and ``gravity`` as there.
        """
        gravity = None if gravity is None else boolean("gravity", gravity)
        with self.gravity_scope():
            return linearize_mod.linearize(self, about, inputs, outputs, actuated=actuated,
                                           gravity=gravity)

    # -- statics --------------------------------------------------------------------------------
    @positional_keywords("gravity", "follower")
    def static_equilibrium(self, tip_force: Sequence[float] = (0.0, 0.0, 0.0),
                           tip_moment: Sequence[float] = (0.0, 0.0, 0.0), *,
                           gravity: bool = True, follower: bool = False, q0: Any = None,
                           method: str = "continuation", rtol: float = 1e-10, atol: float = 0.0,
                           max_iterations: int = 2000, max_step_iterations: int = 12,
                           max_rotation_step: float = 0.5, min_load_step: float = 1e-6,
                           energy_tol: float = 1e-2,
                           allow_unstable: bool = False) -> StaticResult:
        """Static equilibrium under a tip load and/or gravity (see :func:`flexchain.analysis.statics.solve`).

        Parameters
        ----------
        tip_force : sequence of 3 float
            Force at the tip point, N (world axes; tip axes if ``follower``).
        tip_moment : sequence of 3 float
            Moment at the tip, N·m (world axes; tip axes if ``follower``).
        gravity : bool
            Include self-weight and payload weight.
        follower : bool
            The load turns with the tip (default: a dead load, fixed in the world).
        q0, method, rtol, atol, max_iterations, max_step_iterations, max_rotation_step, \
min_load_step, energy_tol, allow_unstable
            Initial guess (rad), solver and its tolerances: see :func:`flexchain.analysis.statics.solve`.
        """
        gravity, follower = boolean("gravity", gravity), boolean("follower", follower)
        with self.gravity_scope():
            return statics.solve(self, tip_force, tip_moment, gravity=gravity, follower=follower,
                                 q0=q0, method=method, rtol=rtol, atol=atol,
                                 max_iterations=max_iterations,
                                 max_step_iterations=max_step_iterations,
                                 max_rotation_step=max_rotation_step,
                                 min_load_step=min_load_step, energy_tol=energy_tol,
                                 allow_unstable=allow_unstable)
