"""The paper's strip under gravities other than the floor's (SI units).

Gravity is a vector in the base frame, m/s²: a base on a ceiling has it along +z, a link hanging
straight down from it along +x, a base on the Moon a sixth of it. The sag mirrors or scales, and
a hanging link's weight stiffens it (its first frequency rises by ~10 %).

    python examples/mounted_gravity.py
"""

from __future__ import annotations

import flexchain as fc

G = fc.STANDARD_GRAVITY
beam = fc.Beam.rectangular(length=0.5, width=0.08, thickness=0.001,
                           youngs_modulus=200e9, density=7850.0)
link = fc.FlexibleLink(beam, segments=20, tip_mass=0.2)

for name, gravity in [("floor", (0.0, 0.0, -G)), ("ceiling", (0.0, 0.0, G)),
                      ("moon", (0.0, 0.0, -1.62)), ("hanging", (G, 0.0, 0.0))]:
    model = fc.build(link, gravity=gravity)
    eq = model.static_equilibrium()
    f1 = model.modes(1, about=eq).frequencies[0]
    print(f"{name:8s} g = {gravity} m/s^2: tip z {eq.tip_displacement[2] * 1e3:+8.3f} mm, "
          f"first mode {f1:.4f} Hz")

# the same in a TOML spec (a top-level key) and on the command line:
#   gravity = [0.0, 0.0, 9.80665]
#   flexchain static examples/paper_arm.toml --gravity 0 0 9.80665
#   flexchain export examples/paper_arm.toml --format mjcf -o arm.xml --gravity 0 0 -1.62
