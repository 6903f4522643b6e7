"""The energy check of the implicit steps (flexchain.analysis.energy_guard).

Finding: at N = 300 the 1e-4 rad random start of the paper arm at dt = 10 ms gained +348 % of
the energy the motion can use in its first 0.04 s: the first step's fixed-point iteration
stalled, and Newton's fallback converged to a spurious root of the step equations 36 % of that
energy higher. References here: energy conservation (no damping; what the inputs do is their
work, computed from the tip's displacement, which the check does not use) and the scheme's
published property that the trapezoidal rule conserves the energy of a linear oscillator.
"""

from __future__ import annotations

import numpy as np
import pytest

import flexchain as fc
from flexchain.analysis.energy_guard import EnergyGuard, linear_gain, linear_swing
from flexchain.analysis.integrators import GeneralizedAlpha, StepState


def _arm(beam: fc.Beam, n: int) -> fc.FlexModel:
    return fc.build(fc.FlexibleLink(beam, segments=n, tip_mass=0.2))


def _energy(model: fc.FlexModel, traj: fc.Trajectory) -> np.ndarray:
    return np.array([sum(model.energy(q, v)) for q, v in zip(traj.q, traj.v)])


def test_spurious_root_at_n300_is_refused(paper_beam: fc.Beam) -> None:
    model = _arm(paper_beam, 300)
    q0 = 1e-4 * np.random.default_rng(1).standard_normal(300)
    sag = model.static_equilibrium()
    e_sag = sum(model.energy(sag.q, np.zeros(300)))
    # Without the check: the finding, reproduced (measured at the default rho_inf 0.7: +327 %
    # of the usable energy at t = 0.05 s, two fallbacks to Newton, no cut; at 0.6: +348 %).
    bare = model.simulate(0.1, dt=0.01, q0=q0, integrator="implicit", energy_tol=None,
                          progress=False)
    e = _energy(model, bare)
    usable = e[0] - e_sag
    assert usable > 0
    assert e.max() - e[0] > 1.0 * usable
    assert bare.info.energy_cuts == 0
    # With it (the default): the steps that gained energy are cut and the halves converge to
    # the physical root (measured: 4 energy cuts, a rise of 0.02 % of the usable energy over
    # 3 s at the default 0.7, none at 0.6); bound: the 1 % of the usable energy.
    traj = model.simulate(0.1, dt=0.01, q0=q0, integrator="implicit", progress=False)
    e = _energy(model, traj)
    assert e.max() - e[0] <= 0.01 * usable
    assert traj.info.energy_cuts >= 1
    assert traj.info.cuts >= traj.info.energy_cuts
    assert traj.times[-1] == pytest.approx(0.1)
    np.testing.assert_allclose(np.diff(traj.times), 0.01, rtol=1e-9)   # output grid kept


@pytest.mark.parametrize("n, size, dt", [(300, 1e-4, 0.01), (100, 1e-2, 0.02)])
def test_the_l_stable_default_gains_no_energy_from_a_rough_start(paper_beam: fc.Beam, n: int,
                                                                 size: float, dt: float) -> None:
    # The random starts on which generalized-α converges to spurious roots (above and below):
    # the L-stable step's |R(iωh)| ≤ 1 at every ωh lets no mode gain energy, so with the check
    # off nothing rises beyond the 1 % of the usable energy allowed above, and nothing is cut.
    model = _arm(paper_beam, n)
    q0 = size * np.random.default_rng(1).standard_normal(n)
    sag = model.static_equilibrium()
    e_sag = sum(model.energy(sag.q, np.zeros(n)))
    traj = model.simulate(0.1, dt=dt, q0=q0, energy_tol=None, progress=False)
    e = _energy(model, traj)
    assert traj.info.energy_cuts == 0 and traj.info.cuts == 0
    assert e.max() - e[0] <= 0.01 * (e[0] - e_sag)


def test_check_that_cannot_be_met_raises_with_what_works(paper_beam: fc.Beam) -> None:
    # A 1e-2 rad random start at N = 100 (end modes at ω_max·h ≈ 8000 for 20 ms): every step,
    # down to 78 µs, gains 0.7 of the motion's energy (measured); silently +80 000 % before the
    # check. It must raise and say what to try. (The start is refused unless its ringing's
    # removal is accepted: accepted here, so that the steps meet the check.)
    model = _arm(paper_beam, 100)
    q0 = 1e-2 * np.random.default_rng(0).standard_normal(100)
    with pytest.raises(fc.errors.SimulationError) as info:
        model.simulate(0.1, dt=0.02, q0=q0, integrator="implicit", rough_start="remove",
                       progress=False)
    text = str(info.value)
    assert "gained" in text and "energy_tol" in text
    assert "smaller dt" in text and "rho_inf" in text


def test_release_under_gravity_does_not_trigger_the_check(paper_beam: fc.Beam) -> None:
    # The undamped release at rho_inf = 1, dt = 5 ms, whose energy stays within 1 % (measured
    # drift 1e-5 of the kinetic energy reached): the check must not fire, here nor at the
    # default at 10 ms. (6 s at N = 50 and 200: tests/analysis/test_integrators.py.)
    model = _arm(paper_beam, 20)
    for rho, dt in ((1.0, 0.005), (None, 0.01)):
        traj = model.simulate(2.0, dt=dt, q0=np.zeros(20), integrator="implicit", rho_inf=rho, progress=False)
        assert traj.info.energy_cuts == 0 and traj.info.cuts == 0
        e = _energy(model, traj)
        kinetic = max(model.energy(q, v)[0] for q, v in zip(traj.q, traj.v))
        assert np.abs(e - e[0]).max() <= 0.01 * kinetic
        assert 0.0 <= traj.info.energy_gain_max <= 1e-3


@pytest.mark.parametrize("follower", [False, True])
def test_tip_force_work_is_counted(paper_beam: fc.Beam, follower: bool) -> None:
    # A 2 N tip force on the arm at rest, no gravity: the energy comes from the load's work,
    # which the check counts; the check must not fire. Independent balance: for a dead load
    # (fixed in the world) the work is F·Δp_tip exactly.
    model = _arm(paper_beam, 10)
    force = np.array([0.0, 0.0, -2.0, 0.0, 0.0, 0.0])
    traj = model.simulate(0.5, dt=0.005, tip_force=force[:3], follower=follower, gravity=False,
                          integrator="implicit", rho_inf=1.0, progress=False)
    assert traj.info.energy_cuts == 0
    assert np.isfinite(traj.q).all()
    if not follower:
        e = np.array([sum(model.energy(q, v, gravity=False)) for q, v in zip(traj.q, traj.v)])
        work = (traj.tip_positions - traj.tip_positions[0]) @ force[:3]
        assert np.abs(e - work).max() <= 0.01 * np.abs(work).max()
    # Measured largest gain per step beyond the work: 7.84e-6 (dead), 7.38e-6 (follower),
    # deterministic; bound: the larger + 50 %.
    assert traj.info.energy_gain_max <= 1.2e-5
    # The load's work is what lets the step pass: the same recorded step, checked as if no
    # load acted, is refused (all its energy then looks created).
    with model.gravity_scope(False):
        scheme = GeneralizedAlpha.from_rho(1.0)
        steps = [StepState(traj.q[k], traj.v[k], traj.q[k], traj.q[k]) for k in (0, 1)]
        assert EnergyGuard(model, follower, scheme, 1e-3).accept(*steps, 0.005, None, force)
        blind = EnergyGuard(model, follower, scheme, 1e-3)
        assert not blind.accept(*[s.copy() for s in steps], 0.005, None, None)
        assert blind.last_gain > 0.5


@pytest.mark.parametrize("rho, bound", [(0.6, 9.4e-5), (None, 3.0e-4)])
def test_torque_work_is_counted(rho: float | None, bound: float) -> None:
    # A hub torque pumping energy into the lateral link (no gravity): the check must not fire.
    link = fc.FlexibleLink(fc.Beam.rectangular(0.5, 0.001, 0.08, 200e9, 7850.0), segments=10,
                           plane="lateral", hub=fc.Hub(inertia=5e-3, axis="z"))
    model = fc.build(link)
    traj = model.simulate(1.0, dt=0.01, torque=lambda t, q, v: 0.05 * (t < 0.5),
                          gravity=False, integrator="implicit", rho_inf=rho, progress=False)
    assert traj.info.energy_cuts == 0 and traj.info.cuts == 0
    # Largest gain of an accepted step beyond the torque's work, measured (deterministic):
    # 6.24e-5 at rho_inf = 0.6, 2.02e-4 at the default 0.7 (the scheme's own step-to-step swing
    # of the half-resolved modes grows with rho_inf: linear_gain 0.60 % and 1.8 %, so the
    # allowances are 1.3 % and 3.7 %); bounds: measured + 50 %.
    assert traj.info.energy_gain_max <= bound
    e = np.array([sum(model.energy(q, v, gravity=False)) for q, v in zip(traj.q, traj.v)])
    work = 0.05 * (np.minimum(traj.q[:, 0], traj.q[np.searchsorted(traj.times, 0.5), 0])
                   - traj.q[0, 0])
    assert e[-1] == pytest.approx(work[-1], rel=0.01)


def test_rtol_steps_are_checked_too(paper_beam: fc.Beam) -> None:
    # Error-controlled steps go through the same check: without it the same run rises 2.1 %
    # of the usable energy with no cut (measured at the default rho_inf 0.7; 0.62 % at 0.6);
    # with it 2 steps are refused (measured) and the energy rises 0.83 % (measured; 0 at 0.6:
    # the bound on the balance sees only the net gain since the start, and the scheme's damping
    # of the end modes first removes energy, which leaves room).
    model = _arm(paper_beam, 300)
    q0 = 1e-4 * np.random.default_rng(1).standard_normal(300)
    sag = model.static_equilibrium()
    e_sag = sum(model.energy(sag.q, np.zeros(300)))
    rises = {}
    for tol in (None, fc.analysis.simulate.ENERGY_TOL):
        traj = model.simulate(0.05, dt=0.01, q0=q0, rtol=1e-2, integrator="implicit",
                              progress=False, energy_tol=tol)
        e = _energy(model, traj)
        usable = e[0] - e_sag
        rises[tol] = (e.max() - e[0]) / usable
        if tol is None:
            assert traj.info.energy_cuts == 0
        else:
            assert traj.info.energy_cuts >= 1
    assert rises[fc.analysis.simulate.ENERGY_TOL] <= 0.01
    assert rises[None] > 0.003                       # measured 0.021: the check did something
    assert rises[None] > rises[fc.analysis.simulate.ENERGY_TOL] + 0.003


@pytest.mark.parametrize("rho", [0.8, 0.9])
def test_spurious_roots_at_light_damping_are_refused(paper_beam: fc.Beam, rho: float) -> None:
    # At rho_inf = 0.8-0.9 the scheme's own step-to-step swing allows 7.3-9.9 % of the
    # motion's energy per step, and spurious roots gaining 4-8 % per step got through it
    # (measured before the bound on the balance since the start: +10 % of the usable energy
    # over 1 s at 0.9, no error). The balance E − E₀ − W may rise only by the tolerance plus
    # the scheme's cumulative swing (0.41 % at 0.8, 3.1 % at 0.9): it must refuse steps here
    # (measured 9 and 14 of the 12 and 21 energy cuts in 0.1 s), and the energy must stay
    # within the 1 % of the usable energy (measured rise 0.02 %, 0.2 %). Without any
    # check the same start rises 61 % of it in 0.3 s at 0.8 (measured) and blows up at 0.9.
    model = _arm(paper_beam, 300)
    q0 = 1e-4 * np.random.default_rng(1).standard_normal(300)
    sag = model.static_equilibrium()
    traj = model.simulate(0.1, dt=0.01, q0=q0, integrator="implicit", rho_inf=rho, progress=False)
    e = _energy(model, traj)
    usable = e[0] - sum(model.energy(sag.q, np.zeros(300)))
    assert e.max() - e[0] <= 0.01 * usable
    info = traj.info
    assert info.energy_balance_cuts >= 1
    assert info.energy_cuts >= info.energy_balance_cuts
    limit = fc.analysis.simulate.ENERGY_TOL + linear_swing(GeneralizedAlpha.from_rho(rho))[1]
    assert 0.0 <= info.energy_balance_max <= limit
    np.testing.assert_allclose(np.diff(traj.times), 0.01, rtol=1e-9)


def _swing_from_the_amplification_matrix(rho: float, omega_h: np.ndarray, phases: int,
                                         steps: int) -> tuple[float, float]:
    """Per-step and cumulative physical-energy rise of Chung & Hulbert's (1993) generalized-α
    on x'' + ω² x = 0, over the largest energy so far, from its amplification matrix.

    Their method: x₁ = x₀ + h v₀ + h²[(½ − β) a₀ + β a₁], v₁ = v₀ + h[(1 − γ) a₀ + γ a₁],
    (1 − α_m) a₁ + α_m a₀ + ω² [(1 − α_f) x₁ + α_f x₀] = 0, with α_m = (2ρ − 1)/(ρ + 1),
    α_f = ρ/(ρ + 1), γ = ½ − α_m + α_f, β = ¼(1 − α_m + α_f)². The start (as flexchain starts):
    a₀ = −ω² x₀ / (1 + β (1 − α_f)/(1 − α_m) ω² h²). Units h = 1; state (x, v, a)."""
    am, af = (2 * rho - 1) / (rho + 1), rho / (rho + 1)
    g, b = 0.5 - am + af, 0.25 * (1 - am + af) ** 2
    w2 = omega_h**2
    # Columns: the images of (x, v, a) = e₁, e₂, e₃; a₁ from the balance with x₁ substituted.
    denom = (1 - am) + w2 * (1 - af) * b
    a1 = np.stack([-(w2 * (1 - af) + w2 * af), -w2 * (1 - af),
                   -(am + w2 * (1 - af) * (0.5 - b))], axis=-1) / denom[:, None]
    x1 = np.array([1.0, 1.0, 0.5 - b]) + b * a1
    v1 = np.array([0.0, 1.0, 1 - g]) + g * a1
    amp = np.stack([x1, v1, a1], axis=-2)                        # (ω, 3, 3)
    phi = np.linspace(0.0, 2 * np.pi, phases, endpoint=False)
    x0 = np.cos(phi)[None, :] * np.ones_like(omega_h)[:, None]
    v0 = -np.sin(phi)[None, :] * omega_h[:, None]
    a0 = -w2[:, None] * x0 / (1 + b * (1 - af) / (1 - am) * w2[:, None])
    z = np.stack([x0, v0, a0], axis=-1)                          # (ω, phase, 3)
    energy = 0.5 * (z[..., 1] ** 2 + w2[:, None] * z[..., 0] ** 2)
    start, top = energy.copy(), energy.copy()
    step_rise = cum_rise = 0.0
    for _ in range(steps):
        z = np.einsum("wij,wpj->wpi", amp, z)
        new = 0.5 * (z[..., 1] ** 2 + w2[:, None] * z[..., 0] ** 2)
        top = np.maximum(top, new)
        step_rise = max(step_rise, float(((new - energy) / top).max()))
        cum_rise = max(cum_rise, float(((new - start) / top).max()))
        energy = new
    return step_rise, cum_rise


@pytest.mark.parametrize("rho", [0.0, 0.6, 0.8, 0.9, 0.95])
def test_linear_swing_against_the_amplification_matrix(rho: float) -> None:
    # An independent grid (ωh from 0.3 to 30, 128 start phases over [0, 2π), 400 steps) of
    # the amplification matrix written out above: the scheme's swing as linear_swing computes
    # it must match the largest found there within 1 % (measured: within 0.12 %), and
    # never be below it by more than that (it is an allowance).
    step, cum = linear_swing(GeneralizedAlpha.from_rho(rho))
    ref_step, ref_cum = _swing_from_the_amplification_matrix(
        rho, np.geomspace(0.3, 30.0, 200), 128, 400)
    assert step == pytest.approx(ref_step, rel=0.01, abs=1e-6)
    assert cum == pytest.approx(ref_cum, rel=0.01, abs=1e-6)
    assert linear_gain(GeneralizedAlpha.from_rho(rho)) == step


def test_linear_gain_of_the_scheme() -> None:
    # The trapezoidal rule (rho_inf = 1) conserves a linear oscillator's energy exactly: no
    # allowance. For rho_inf < 1 the physical energy of the half-resolved modes is not monotone
    # from step to step (measured 0.0060 at 0.6, 0.036 at 0.8), and grows with rho_inf up to
    # 0.9 (0.049).
    assert max(linear_swing(GeneralizedAlpha.from_rho(1.0))) <= 1e-7
    gains = [linear_gain(GeneralizedAlpha.from_rho(r)) for r in (0.3, 0.6, 0.8, 0.9)]
    assert all(0.0 < g < 0.1 for g in gains)
    assert gains == sorted(gains)


def test_tabulated_swing_is_the_computed_one() -> None:
    # The default schemes' swing is read from a table (no 0.2 s in the first simulation): it
    # must be what the recurrence gives (to rounding: numpy's sin/cos may differ by an ulp
    # between machines), for the schemes the integrators use by default.
    from flexchain.analysis.energy_guard import TABULATED_SWING, computed_swing

    defaults = {GeneralizedAlpha.from_rho(fc.analysis.simulate.DEFAULT_RHO_INF), GeneralizedAlpha.from_rho(1.0)}
    assert set(TABULATED_SWING) == defaults
    for scheme, value in TABULATED_SWING.items():
        assert linear_swing(scheme) is value
        assert value == pytest.approx(computed_swing(scheme), rel=1e-12, abs=1e-20)


@pytest.mark.parametrize("integrator", ["explicit", "radau", "bdf"])
@pytest.mark.parametrize("option", [{"energy_tol": 1e-2}, {"energy_tol": None},
                                    {"newton_tol": 1e-8}, {"max_newton": 5}])
def test_implicit_only_options_are_refused_elsewhere(paper_beam: fc.Beam, integrator: str,
                                                     option: dict) -> None:
    # The explicit and scipy integrators have no energy check and no Newton iteration: a
    # non-default value would be silently ignored; it is refused, naming option and integrator.
    model = _arm(paper_beam, 3)
    (name, value), = option.items()
    with pytest.raises(fc.errors.SpecError, match=name) as info:
        model.simulate(0.01, integrator=integrator, progress=False, **option)
    assert repr(integrator) in str(info.value)
    model.simulate(0.001, dt=1e-4, integrator=integrator, progress=False)   # defaults: fine


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), "x"])
def test_bad_energy_tol(paper_beam: fc.Beam, bad) -> None:
    model = _arm(paper_beam, 3)
    with pytest.raises(fc.errors.SpecError, match="energy_tol"):
        model.simulate(0.05, energy_tol=bad, progress=False)


def test_small_gains_that_add_up_are_refused(paper_beam: fc.Beam) -> None:
    # Steps that each gain 2 % of the motion's energy pass the per-step bound at rho_inf = 0.9
    # (1e-3 + 2 × 4.9 %), but the balance since the start may rise only 1e-3 + 3.1 %: the
    # second such step is refused by the balance bound, and a loss first leaves room for as
    # much gain (what the bound does not see). Energies are given (cached on the states).
    model = _arm(paper_beam, 3)
    scheme = GeneralizedAlpha.from_rho(0.9)
    z = np.zeros(3)

    def state(total: float) -> StepState:
        return StepState(z, z, z, z, (total, 1.0))                 # 1 J of motion

    guard = EnergyGuard(model, False, scheme, 1e-3)

    def keeps(e0: float, e1: float) -> bool:             # a step the driver then keeps
        passed = guard.accept(state(e0), state(e1), 0.01, None, None)
        if passed:
            guard.commit()
        return passed

    assert guard.limit == pytest.approx(1e-3 + 2 * linear_gain(scheme))
    assert guard.balance_limit == pytest.approx(1e-3 + linear_swing(scheme)[1])
    assert keeps(0.0, 0.02)
    assert not keeps(0.02, 0.04)
    assert guard.last_kind == "balance" and guard.last_gain == pytest.approx(0.04)
    assert guard.balance_refusals == 1
    assert guard.balance_worst == pytest.approx(0.02)
    assert keeps(0.02, -0.03)      # a loss of 5 %
    assert keeps(-0.03, -0.01)
    assert keeps(-0.01, 0.01)
    assert keeps(0.01, 0.03)      # balance 0.03 < 0.032
    assert not keeps(0.03, 0.05)
    assert guard.balance_refusals == 2
    # A trial step that passes but is not kept (an error-controlled step rejected for its
    # error) leaves the balance as it was.
    balance = guard.balance
    assert guard.accept(state(0.03), state(0.0), 0.01, None, None)
    assert guard.balance == balance
    # The per-step bound still refuses a single large gain (a spurious root, 0.11 of it).
    fresh = EnergyGuard(model, False, scheme, 1e-3)
    assert not fresh.accept(state(0.0), state(0.11), 0.01, None, None)
    assert fresh.last_kind == "step"


@pytest.mark.parametrize("integrator", ["sdirk", "implicit"])
@pytest.mark.parametrize("load", ["moment", "follower force"])
def test_a_constant_tip_load_from_rest_is_not_taken_for_an_energy_gain(
        paper_beam: fc.Beam, integrator: str, load: str) -> None:
    # From rest the tip's velocity at a step's start is zero and an L-stable step leaves it at
    # that of the resolved modes: the load's work counted from the end velocities was about 0
    # and the check refused every step. Counted from the tip's turn and move, nothing is cut,
    # and the energy never rises above the start's plus the load's work, here computed apart:
    # a planar strip's tip angle is the sum of its joint angles, its x the sum of the segments'
    # projections.
    model = fc.build(fc.FlexibleLink(paper_beam, segments=20, tip_mass=0.2))
    kw = (dict(tip_moment=(0.0, 0.05, 0.0)) if load == "moment"
          else dict(tip_force=(0.0, 0.0, -1.0), follower=True))
    traj = model.simulate(0.1, gravity=False, integrator=integrator, progress=False, **kw)
    assert traj.info.energy_cuts == 0 and traj.info.cuts == 0
    e = np.array([sum(model.energy(q, v, gravity=False)) for q, v in zip(traj.q, traj.v)])
    if load == "moment":
        angle = traj.q.sum(axis=1)        # rad; the y axis turns the tip by +Σq (it points down)
        work = 0.05 * (angle - angle[0])
        assert work[-1] > 0.0
        assert np.all(e - e[0] <= work + 1e-3 * np.abs(work).max())
