"""flexchain against Drake on the default URDF: statics, modes, and 1 s of a release and a slew.

The model in Drake is what a Drake user gets: ``flexchain.export.drake.add_to_plant`` on the
URDF that ``flexchain.urdf_string`` writes by default (Drake's parser, plus the springs, the
motors' rotor inertia and the clamp's weld), in a continuous ``MultibodyPlant`` with flexchain's
gravity (9.80665 m/s² along −z).

1. Statics and modes, for the examples' specs and a hub link: the tip under gravity from a root
   solve of Drake's own spring and gravity forces (driven joints held at zero), and the first
   three natural frequencies from Drake's mass matrix and springs (driven joints locked),
   against flexchain's ``static_equilibrium`` and ``natural_frequencies``.
2. Dynamics, 1 s each:
   (a) release: the seed paper's arm (500 × 80 × 1 mm steel, 0.2 kg payload, N = 10 and 50,
       undamped), straight and at rest, released under gravity;
   (b) hub slew: a 500 × 1 × 80 mm steel strip bending in the horizontal plane (N = 10,
       ζ = 1 %) on a hub of 5e-3 kg·m² about z (damping 1e-3 N·m·s/rad), driven by one period
       of 0.05 sin(2πt/0.4) N·m through the hub's ``JointActuator``, then left to vibrate.
   Reference: flexchain's trapezoidal step (``rho_inf=1``) at 0.1 ms; its own error is a third
   of its difference to the same scheme at 0.2 ms. Drake: ``Simulator`` with ``radau3`` and
   ``runge_kutta3`` (its default) under error control, the target accuracy lowered 1e-2, 1e-3,
   ... until the tip error is within 1 % of the peak tip excursion, then one decade further
   (how close Drake gets to flexchain's reference); the state is logged at every step. Tip
   error: the largest distance to the reference at Drake's steps (reference interpolated
   linearly: its error at 0.1 ms is < 1e-7 of the peak), mm and over the peak excursion. flexchain
   itself: its default integrator at dt = 10 ms and 1 ms for scale. Wall times are one run on a
   shared machine: noisy.

    python benchmarks/bench_drake.py
"""

from __future__ import annotations

import math
import platform
import time
from importlib.metadata import version
from pathlib import Path

import numpy as np
import scipy.linalg
import scipy.optimize

import flexchain as fc
from flexchain.export.drake import add_to_plant
from flexchain.io.spec import load_spec

try:
    from pydrake.all import (
        DiagramBuilder,
        LeafSystem,
        LogVectorOutput,
        MultibodyForces,
        MultibodyPlant,
        ResetIntegratorFromFlags,
        Simulator,
        TriggerType,
    )
except ImportError:  # pragma: no cover
    raise SystemExit('this benchmark needs Drake: pip install "flexchain[drake]"') from None

REPO = Path(__file__).resolve().parents[1]
G = 9.80665
REF_DT = 1e-4
TARGET = 0.01
ACCURACIES = (1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7)


def plant_of(src: object) -> tuple[MultibodyPlant, object]:
    plant = MultibodyPlant(0.0)
    instance = add_to_plant(src, plant)
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -G])
    plant.Finalize()
    return plant, instance


def statics_and_modes(name: str, src: object) -> str:
    fm = fc.build(src)
    plant, instance = plant_of(src)
    ctx = plant.CreateDefaultContext()
    index = np.array([plant.GetJointByName(n, instance).velocity_start() for n in fm.joint_names])
    el = np.asarray(fm.elastic, dtype=bool)
    forces = MultibodyForces(plant)
    zero = np.zeros(plant.num_velocities())

    def residual(qe: np.ndarray) -> np.ndarray:
        q = np.zeros(plant.num_positions())
        q[index[el]] = qe
        plant.SetPositions(ctx, q)
        plant.CalcForceElementsContribution(ctx, forces)
        return plant.CalcInverseDynamics(ctx, zero, forces)[index[el]]

    sol = scipy.optimize.root(residual, np.zeros(int(el.sum())), method="hybr", tol=1e-14)
    residual(sol.x)
    frame = plant.GetFrameByName(fm.tip_frame, instance)
    tip = plant.CalcPointsPositions(ctx, frame, np.zeros(3), plant.world_frame()).ravel()
    eq = fm.static_equilibrium(gravity=True)
    sag = float(np.linalg.norm(eq.tip_position - fm.tip_position(np.zeros(fm.nq))))
    plant.SetPositions(ctx, np.zeros(plant.num_positions()))
    mass = plant.CalcMassMatrix(ctx)[np.ix_(index, index)]
    k = np.array(fm.stiffness)   # Drake's springs are these (checked in the tests)
    w2 = scipy.linalg.eigh(np.diag(k[el]), mass[np.ix_(el, el)], eigvals_only=True)
    hz = np.sqrt(w2[:3]) / (2 * math.pi)
    ours = fm.natural_frequencies(3)
    diff = float(np.linalg.norm(tip - eq.tip_position))
    return (f"  {name:<22} {fm.nv:>4} {sag * 1e3:>10.4g} {diff:>12.2e} {diff / sag:>10.1e} "
            f"{' '.join(f'{f:.6g}' for f in ours):>28} {np.abs(hz / ours - 1).max():>10.1e}")


class Torque(LeafSystem):
    """A hub torque τ(t), N·m, on the plant's actuation input."""

    def __init__(self, nu: int, torque) -> None:
        super().__init__()
        self.torque = torque
        self.DeclareVectorOutputPort("u", nu, self.calc)

    def calc(self, context, out) -> None:
        value = np.zeros(out.size())
        value[0] = self.torque(context.get_time())
        out.SetFromVector(value)


def drake_run(src: object, q0: np.ndarray | None, torque, scheme: str, accuracy: float
              ) -> tuple[float, np.ndarray, np.ndarray]:
    """(wall s, step times s, tip positions m) of 1 s in Drake at a target accuracy."""
    fm = fc.build(src)
    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(0.0))
    instance = add_to_plant(src, plant)
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -G] if torque is None else
                                                     [0.0, 0.0, 0.0])
    plant.Finalize()
    if plant.num_actuators():
        source = builder.AddSystem(Torque(plant.num_actuators(),
                                          torque if torque is not None else (lambda t: 0.0)))
        builder.Connect(source.get_output_port(0), plant.get_actuation_input_port())
    logger = LogVectorOutput(plant.get_state_output_port(), builder, {TriggerType.kPerStep})
    diagram = builder.Build()
    sim = Simulator(diagram)
    ctx = plant.GetMyMutableContextFromRoot(sim.get_mutable_context())
    index = np.array([plant.GetJointByName(n, instance).position_start() for n in fm.joint_names])
    q = np.zeros(plant.num_positions())
    if q0 is not None:
        q[index] = q0
    plant.SetPositions(ctx, q)
    integ = ResetIntegratorFromFlags(sim, scheme, 0.05)
    integ.set_target_accuracy(accuracy)
    start = time.perf_counter()
    sim.Initialize()
    sim.AdvanceTo(1.0)
    wall = time.perf_counter() - start
    log = logger.FindLog(sim.get_context())
    frame = plant.GetFrameByName(fm.tip_frame, instance)
    c = plant.CreateDefaultContext()
    tips = []
    for x in log.data().T:
        plant.SetPositions(c, x[: plant.num_positions()])
        tips.append(plant.CalcPointsPositions(c, frame, np.zeros(3), plant.world_frame()).ravel())
    return wall, log.sample_times(), np.array(tips)


def error(times: np.ndarray, tips: np.ndarray, ref_t: np.ndarray, ref: np.ndarray) -> float:
    ours = np.column_stack([np.interp(times, ref_t, ref[:, i]) for i in range(3)])
    return float(np.linalg.norm(tips - ours, axis=1).max())


def dynamics(name: str, src: object, torque) -> None:
    fm = fc.build(src)
    gravity = torque is None
    tau = (None if torque is None else
           (lambda t, q, v: np.r_[torque(t), np.zeros(fm.nv - 1)]))
    start = time.perf_counter()
    ref_traj = fm.simulate(1.0, dt=REF_DT, integrator="implicit", rho_inf=1.0, gravity=gravity,
                           progress=False, torque=tau)
    coarse = fm.simulate(1.0, dt=2 * REF_DT, integrator="implicit", rho_inf=1.0,
                         gravity=gravity, progress=False, torque=tau)
    ref_t, ref = ref_traj.times, ref_traj.tip_positions
    peak = float(np.linalg.norm(ref - ref[0], axis=1).max())
    own = error(coarse.times, coarse.tip_positions, ref_t, ref) / 3.0
    print(f"\n{name}: nv = {fm.nv}, peak tip excursion {peak * 1e3:.2f} mm; reference "
          f"(trapezoidal, 0.1 ms, {time.perf_counter() - start:.1f} s): own error ~{own / peak:.1e}"
          " of the peak")
    print(f"  {'method':<30} {'steps':>7} {'wall s':>9} {'tip err mm':>11} {'err/peak':>9}")
    for dt in (1e-2, 1e-3):
        t0 = time.perf_counter()
        traj = fm.simulate(1.0, dt=dt, integrator="implicit", gravity=gravity, progress=False,
                           torque=tau)
        wall = time.perf_counter() - t0
        err = error(traj.times, traj.tip_positions, ref_t, ref)
        print(f"  {f'flexchain dt={dt * 1e3:g} ms':<30} {len(traj.times) - 1:>7} {wall:>9.3g} "
              f"{err * 1e3:>11.4g} {err / peak:>9.2e}")
    for scheme in ("radau3", "runge_kutta3"):
        met = 0
        for accuracy in ACCURACIES:
            wall, t, tips = drake_run(src, None, torque, scheme, accuracy)
            err = error(t, tips, ref_t, ref)
            print(f"  {f'Drake {scheme} acc={accuracy:g}':<30} {len(t) - 1:>7} {wall:>9.3g} "
                  f"{err * 1e3:>11.4g} {err / peak:>9.2e}")
            met += err <= TARGET * peak
            if met == 2:
                break


def main() -> None:
    print(f"flexchain {fc.__version__}, drake {version('drake')}, pin {version('pin')}, "
          f"numpy {np.__version__}, Python {platform.python_version()}, {platform.machine()}")
    print("\n1. statics under gravity and the first three frequencies, Drake vs flexchain")
    print(f"  {'model':<22} {'nv':>4} {'sag mm':>10} {'tip diff m':>12} {'diff/sag':>10} "
          f"{'flexchain f1..f3 Hz':>28} {'max rel':>10}")
    paper = load_spec(REPO / "examples" / "paper_arm.toml")
    hub = fc.FlexibleLink(fc.Beam.rectangular(0.5, 0.03, 0.002, 200e9, 7850.0), segments=6,
                          hub=fc.Hub(5e-3), tip_mass=0.1)
    for name, src in (("paper_arm.toml", paper),
                      ("two_link_arm.toml", load_spec(REPO / "examples" / "two_link_arm.toml")),
                      ("hub link (rotor 5e-3)", hub)):
        print(statics_and_modes(name, src))
    print("\n2. one second of dynamics; target: tip error <= 1 % of the peak excursion")
    beam = fc.Beam.rectangular(0.5, 0.08, 0.001, 200e9, 7850.0)
    for n in (10, 50):
        dynamics(f"(a) release under gravity, paper arm N = {n}",
                 fc.FlexibleLink(beam, segments=n, tip_mass=0.2), None)
    strip = fc.Beam.rectangular(0.5, 0.001, 0.08, 200e9, 7850.0)
    slew = fc.FlexibleLink(strip, segments=10, plane="lateral", damping_ratio=0.01,
                           hub=fc.Hub(inertia=5e-3, axis="z", damping=1e-3))
    dynamics("(b) hub slew, N = 10", slew,
             lambda t: 0.05 * math.sin(2 * math.pi * t / 0.4) if t < 0.4 else 0.0)


if __name__ == "__main__":
    main()
