"""An MJCF hinge chain equivalent to a flexchain Chain, for the MuJoCo comparison (benchmarks only).

Each elastic joint becomes a MuJoCo hinge with the same stiffness and damping, each rigid piece a
body with the same mass, centre of mass and principal inertia; pieces welded to the world are
dropped (they do not move) and the payload is welded to the last piece.
"""

from __future__ import annotations

import flexchain as fc


def _f(x: float) -> str:
    return repr(float(x))


def mjcf_string(chain: fc.Chain, timestep: float) -> str:
    """MJCF text of ``chain`` (serial, revolute joints), with the given time step, s."""
    bodies = {b.name: b for b in chain.bodies}
    children: dict[str, list[fc.Joint]] = {}
    for j in chain.joints:
        children.setdefault(j.parent, []).append(j)

    def inertial(b: fc.Body) -> str:
        if b.mass <= 0.0:
            return ""
        ixx, iyy, izz = (_f(max(x, 1e-12)) for x in b.inertia[:3])
        com = " ".join(_f(c) for c in b.com)
        return f'<inertial pos="{com}" mass="{_f(b.mass)}" diaginertia="{ixx} {iyy} {izz}"/>'

    def body(joint: fc.Joint, moving: bool) -> str:
        b = bodies[joint.child]
        pos = " ".join(_f(c) for c in joint.origin)
        inner = ""
        if joint.role != "fixed":
            ax = " ".join(_f(a) for a in joint.axis)
            inner += (f'<joint name="{joint.name}" type="hinge" axis="{ax}" '
                      f'stiffness="{_f(joint.stiffness)}" damping="{_f(joint.damping)}" '
                      'springref="0"/>')
        inner += inertial(b)
        inner += "".join(body(c, True) for c in children.get(b.name, []))
        return f'<body name="{b.name}" pos="{pos}">{inner}</body>'

    world = "".join(body(j, False) for j in children.get("base", []))
    return (f'<mujoco model="{chain.name}"><option timestep="{_f(timestep)}" gravity="0 0 -9.80665" '
            f'integrator="Euler"/><worldbody>{world}</worldbody></mujoco>')
