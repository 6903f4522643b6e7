"""Hand-made bugs, put in one at a time in a scratch copy of src/.

Usage: ``nice -n 10 .venv/bin/python tools/hand_bugs.py [KEY ...]``. For each bug it copies
``src/`` and ``urdf_templates/`` to a temporary folder, applies the edit there, runs the test
files named for it with that copy first on PYTHONPATH, and prints which tests failed. A bug
that no test catches prints SURVIVED. docs/testing.md describes how the list is used.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

MUTANTS = [
    ("damping_wrong_joints", "src/flexchain/chain/chain.py",
     "d_i = _damping_value(link, kind, k - 1, k_i, beta)",
     "d_i = _damping_value(link, kind, link.segments - k, k_i, beta)"),
    ("spring_reference_zero", "src/flexchain/io/urdf_read.py",
     "reference[ref] = parse_float(None if ref_el is None else ref_el.text,",
     "reference[ref] = 0.0 * parse_float(None if ref_el is None else ref_el.text,"),
    ("circular_r2", "src/flexchain/description/section.py",
     "r2 = (self.diameter / 2.0) ** 2\n        transverse = mass * (3.0 * r2 + length**2) / 12.0",
     "r2 = (self.diameter / 2.0) ** 2\n        transverse = mass * (r2 + length**2) / 12.0"),
    ("tube_r2", "src/flexchain/description/section.py",
     "r2 = (self.outer_diameter**2 + self.inner_diameter**2) / 4.0\n        transverse = mass * (3.0 * r2 + length**2) / 12.0",
     "r2 = (self.outer_diameter**2 + self.inner_diameter**2) / 4.0\n        transverse = mass * (r2 + length**2) / 12.0"),
    ("hub_y_inertia_axis", "src/flexchain/chain/chain.py",
     '"y": (j / 2, j, j / 2)}', '"y": (j / 2, j / 2, j)}'),
    ("follower_ignored_in_simulation", "src/flexchain/analysis/simulate.py",
     '            if integrator in ("radau", "bdf"):',
     '            follower = False\n            if integrator in ("radau", "bdf"):'),
    ("cli_width_thickness_swapped", "src/flexchain/cli/main.py",
     "Beam.rectangular(a.length, a.width, a.thickness, **common)",
     "Beam.rectangular(a.length, a.thickness, a.width, **common)"),
    ("cli_tip_moment_ignored", "src/flexchain/cli/main.py",
     "eq = model.static_equilibrium(tip_force=force, tip_moment=a.tip_moment,",
     "eq = model.static_equilibrium(tip_force=force, tip_moment=(0.0, 0.0, 0.0),"),
    ("cli_about_gravity_ignored", "src/flexchain/cli/main.py",
     "about: Any = model.static_equilibrium(q0=pose) if a.about_gravity else None",
     "about: Any = None"),
    ("cli_release_sign", "src/flexchain/cli/main.py",
     "q0 = model.static_equilibrium(tip_force=a.release, gravity=gravity, q0=q0).q",
     "q0 = model.static_equilibrium(tip_force=[-f for f in a.release], gravity=gravity, q0=q0).q"),
    ("view_curve_2EI", "src/flexchain/view/viewer.py",
     "length, ei = link.beam.length, link.flexural_rigidity",
     "length, ei = link.beam.length, 2 * link.flexural_rigidity"),
    ("view_ghost_at_q", "src/flexchain/view/viewer.py",
     "self._ghost.display(np.where(fm.elastic, fm.q_ref, self.check_q))", "self._ghost.display(self.check_q)"),
    ("view_arrow_reversed", "src/flexchain/view/viewer.py",
     "direction = force / np.linalg.norm(force)", "direction = -force / np.linalg.norm(force)"),
    # branch mutview: bugs in what the viewer draws that the old view tests let through
    ("view_animate_ignores_speed", "src/flexchain/view/viewer.py",
     "t = times[0] + k / fps * speed", "t = times[0] + k / fps"),
    ("view_piece_coloured_by_next_joint", "src/flexchain/view/viewer.py",
     "joint_of_body[jid] = moments[idx]",
     "joint_of_body[jid] = moments[min(idx + 1, len(moments) - 1)]"),
    ("view_arrow_cone_not_normalised", "src/flexchain/view/viewer.py",
     "side /= np.linalg.norm(side)", "side = side"),
    ("view_elastica_upward", "src/flexchain/view/viewer.py",
     "tip_force=(0.0, -p)", "tip_force=(0.0, p)"),
    ("view_play_ignores_speed", "src/flexchain/view/viewer.py",
     "lag = (float(t) - t0) / speed -", "lag = (float(t) - t0) -"),
    ("view_animate_turns_cylinders_twice", "src/flexchain/view/viewer.py",
     "frame[path].set_transform(placement.homogeneous)",
     "frame[path].set_transform(placement.homogeneous @ np.array([[1.0, 0, 0, 0], [0, 0, -1.0, 0], "
     "[0, 1.0, 0, 0], [0, 0, 0, 1.0]]) if 'Cylinder' in repr(self._visual.geometryObjects[paths.index(path)].geometry) "
     "else placement.homogeneous)"),
    # branch mutview3: the last realistic survivors of the view and cli samples
    ("view_opens_browser_by_default", "src/flexchain/view/viewer.py",
     "open: bool = False,", "open: bool = True,"),
    ("view_package_dirs_dropped", "src/flexchain/view/viewer.py",
     "                package_dirs=[str(d) for d in package_dirs or ()])", "                )"),
    ("view_mesh_error_text_lost", "src/flexchain/view/viewer.py",
     'raise FlexchainError(f"could not read the URDF\'s visual geometry: {exc} (a robot\'s "\n'
     '                                 "meshes need package_dirs=, the folders holding its "\n'
     '                                 "packages)") from None',
     "raise FlexchainError(None) from None"),
    ("view_colour_scale_without_vmax", "src/flexchain/view/viewer.py",
     "moment_colors(np.array(list(colors.values())), vmax if vmax > 0 else None)",
     "moment_colors(np.array(list(colors.values())), )"),
    ("view_arrow_scale_flattened", "src/flexchain/view/viewer.py",
     "np.ptp(fm.centerline(fm.neutral()), axis=0)", "np.ptp(fm.centerline(fm.neutral()), axis=None)"),
    ("view_reference_choices_in_capitals", "src/flexchain/view/viewer.py",
     "\"'euler-bernoulli', 'elastica' or 'both'\")", "\"'EULER-BERNOULLI', 'ELASTICA' OR 'BOTH'\")"),
    ("cli_view_zmq_url_ignored", "src/flexchain/cli/main.py",
     "Viewer(model, zmq_url=a.zmq_url, package_dirs=dirs)",
     "Viewer(model, zmq_url=None, package_dirs=dirs)"),
    ("actuator_torque_sign", "src/flexchain/analysis/statics.py",
     "actuator = np.where(fm.elastic, 0.0, r)", "actuator = np.where(fm.elastic, 0.0, -r)"),
    ("linear_rotation_outputs_translation_rows", "src/flexchain/analysis/linearize.py",
     'c_rows, out_names = _maps(fm, jac, outputs, "hub_angle", lambda n: n.startswith("tip_r"))',
     'c_rows, out_names = _maps(fm, jac, outputs, "hub_angle", lambda n: False)'),
    # branch mutst3: the survivors of the integrator's statics sample that tests now kill
    # (the sample's names, flexchain.analysis.statics.…__mutmut_N, shortened; the same edits on this
    # code, whose failure messages were reworded)
    ('statics_rotation_vector_12', "src/flexchain/analysis/statics.py",
     '        if j == 0:\n            continue\n        before',
     '        if j == 1:\n            continue\n        before'),
    ('statics_rotation_vector_44', "src/flexchain/analysis/statics.py",
     'w = _lift(data.oMi[j].rotation, w)\n            continue',
     'w = _lift(data.oMi[j].rotation, w)\n            break'),
    ('statics_torque_76', "src/flexchain/analysis/statics.py",
     'dead_load_tangent(q, fm.tip_joint, p, self.force, n_o)',
     'dead_load_tangent(q, fm.tip_joint, p, n_o)'),
    ('statics_branch_switch_6', "src/flexchain/analysis/statics.py",
     'tf = at.t[np.ix_(free, free)]',
     'tf = at.t[np.ix_(free, )]'),
    ('statics_branch_switch_81', "src/flexchain/analysis/statics.py",
     '(" (its mirror image is an equally valid answer)"',
     '("XX (its mirror image is an equally valid answer)XX"'),
    ('statics_minimize_78', "src/flexchain/analysis/statics.py",
     'method="trust-exact",\n                                          options={"gtol": gtol, "maxiter": budget})',
     'method="trust-exact",\n                                          )'),
    ('statics_minimize_100', "src/flexchain/analysis/statics.py",
     'return ok and self.positive_definite(t), qn, t',
     'return ok or self.positive_definite(t), qn, t'),
    ('statics_minimize_62', "src/flexchain/analysis/statics.py",
     'if budget <= 0:\n            return False, q, np.zeros((0, 0))',
     'if budget <= 0:\n            return True, q, np.zeros((0, 0))'),
    ('statics_minimize_63', "src/flexchain/analysis/statics.py",
     'if budget <= 0:\n            return False, q, np.zeros((0, 0))',
     'if budget <= 0:\n            return False, q, np.zeros(None)'),
    ('statics_snap_11', "src/flexchain/analysis/statics.py",
     'raise self._fail(f"no equilibrium near load fraction {target:.4g} and {why}",\n                             cur.q, math.nan)',
     'raise self._fail(f"no equilibrium near load fraction {target:.4g} and {why}",\n                             math.nan)'),
    ('statics_snap_7', "src/flexchain/analysis/statics.py",
     'raise self._fail(f"no equilibrium near load fraction {target:.4g} and {why}",\n                             cur.q, math.nan)',
     'raise self._fail(None,\n                             cur.q, math.nan)'),
    ('statics_continuation_52', "src/flexchain/analysis/statics.py",
     'raise self._fail(f"more than {MAX_LOAD_INCREMENTS} load increments tried "\n                                 f"(max_rotation_step = {step_cap:.4g} rad is small for this "\n                                 f"load)", cur.q, math.nan)',
     'raise self._fail(cur.q, math.nan)'),
    ('statics_continuation_77', "src/flexchain/analysis/statics.py",
     'if budget <= 0:\n                raise',
     'if budget < 0:\n                raise'),
    ('statics_continuation_86', "src/flexchain/analysis/statics.py",
     'raise self._fail("the iteration budget was used up"',
     'raise self._fail("THE ITERATION BUDGET WAS USED UP"'),
    ('statics_continuation_110', "src/flexchain/analysis/statics.py",
     '> 2.0 * step_cap',
     '> 3.0 * step_cap'),
    ('statics_continuation_175', "src/flexchain/analysis/statics.py",
     '                self.steps += 1\n                # Grow',
     '                self.steps = 1\n                # Grow'),
    ('statics_point_28', "src/flexchain/analysis/statics.py",
     'q, math.nan) from None',
     'q, None) from None'),
    ('statics_solve_205', "src/flexchain/analysis/statics.py",
     '("reached an unstable equilibrium" if ok',
     '("XXreached an unstable equilibriumXX" if ok'),
    ("statics_tolerance_4", "src/flexchain/analysis/statics.py",
     'elastic = fm.stiffness[free] * (q[free] - fm.q_ref[free])',
     'elastic = fm.stiffness[free] * (q[free] + fm.q_ref[free])'),
    # session 18: the error control's retries
    ("retry_compares_with_the_rejected_trial", "src/flexchain/analysis/simulate.py",
     "            self.held.tau, self.held.w = self._base_inputs",
     "            pass"),
    ("start_acceleration_not_resampled_at_t0", "src/flexchain/analysis/simulate.py",
     "        if self.held.sample(t, h, s.q, s.v):",
     "        if self.held.sample(t, h, s.q, s.v) and t > 0.0:"),
]

#: The test selections that should catch each bug.
TESTS: dict[str, list[str]] = {
    'damping_wrong_joints': ['tests/test_off_defaults.py', 'tests/io/test_urdf_write.py::test_round_trip_is_exact'],
    'spring_reference_zero': ['tests/test_off_defaults.py'],
    'circular_r2': ['tests/test_off_defaults.py', 'tests/io/test_urdf_write.py::test_round_trip_is_exact'],
    'tube_r2': ['tests/test_off_defaults.py', 'tests/io/test_urdf_write.py::test_round_trip_is_exact'],
    'hub_y_inertia_axis': ['tests/test_off_defaults.py', 'tests/cli/test_cli_numbers.py'],
    'follower_ignored_in_simulation': ['tests/test_off_defaults.py', 'tests/cli/test_cli_numbers.py'],
    'cli_width_thickness_swapped': ['tests/cli/test_cli_numbers.py'],
    'cli_tip_moment_ignored': ['tests/cli/test_cli_numbers.py'],
    'cli_about_gravity_ignored': ['tests/cli/test_cli_numbers.py'],
    'cli_release_sign': ['tests/cli/test_cli_numbers.py'],
    'view_curve_2EI': ['tests/view/test_view_overlays.py', 'tests/cli/test_cli_numbers.py::test_view_html_overlays'],
    'view_ghost_at_q': ['tests/view/test_view_overlays.py'],
    'view_arrow_reversed': ['tests/view/test_view_overlays.py'],
    'view_animate_ignores_speed': ['tests/view/test_view.py', 'tests/view/test_view_overlays.py'],
    'view_piece_coloured_by_next_joint': ['tests/view/test_view.py', 'tests/view/test_view_overlays.py'],
    'view_arrow_cone_not_normalised': ['tests/view/test_view.py', 'tests/view/test_view_overlays.py'],
    'view_elastica_upward': ['tests/view/test_view.py', 'tests/view/test_view_overlays.py'],
    'view_play_ignores_speed': ['tests/view/test_view.py', 'tests/view/test_view_overlays.py'],
    'view_animate_turns_cylinders_twice': ['tests/view/test_view.py', 'tests/view/test_view_overlays.py'],
    # only this test: with the bug in, any other viewer would start a real browser
    'view_opens_browser_by_default': ['tests/view/test_view.py::test_no_browser_opens_unless_asked'],
    'view_package_dirs_dropped': ['tests/view/test_view.py', 'tests/view/test_view_overlays.py'],
    'view_mesh_error_text_lost': ['tests/view/test_view.py', 'tests/view/test_view_overlays.py'],
    'view_colour_scale_without_vmax': ['tests/view/test_view.py', 'tests/view/test_view_overlays.py'],
    'view_arrow_scale_flattened': ['tests/view/test_view.py', 'tests/view/test_view_overlays.py'],
    'view_reference_choices_in_capitals': ['tests/view/test_view.py', 'tests/view/test_view_overlays.py'],
    'cli_view_zmq_url_ignored': ['tests/cli/test_cli_numbers.py'],
    'actuator_torque_sign': ['tests/test_off_defaults.py'],
    'linear_rotation_outputs_translation_rows': ['tests/test_off_defaults.py'],
    'statics_rotation_vector_12': ['tests/analysis/test_statics.py'],
    'statics_rotation_vector_44': ['tests/analysis/test_statics.py'],
    'statics_torque_76': ['tests/analysis/test_statics.py'],
    'statics_branch_switch_6': ['tests/analysis/test_statics.py'],
    'statics_branch_switch_81': ['tests/analysis/test_statics.py'],
    'statics_minimize_78': ['tests/analysis/test_statics.py'],
    'statics_minimize_100': ['tests/analysis/test_statics.py'],
    'statics_minimize_62': ['tests/analysis/test_statics.py'],
    'statics_minimize_63': ['tests/analysis/test_statics.py'],
    'statics_snap_11': ['tests/analysis/test_statics.py'],
    'statics_snap_7': ['tests/analysis/test_statics.py'],
    'statics_continuation_52': ['tests/analysis/test_statics.py'],
    'statics_continuation_77': ['tests/analysis/test_statics.py'],
    'statics_continuation_86': ['tests/analysis/test_statics.py'],
    'statics_continuation_110': ['tests/analysis/test_statics.py'],
    'statics_continuation_175': ['tests/analysis/test_statics.py'],
    'statics_point_28': ['tests/analysis/test_statics.py'],
    'statics_solve_205': ['tests/analysis/test_statics.py'],
    'statics_tolerance_4': ['tests/analysis/test_statics.py'],
    'retry_compares_with_the_rejected_trial': ['tests/analysis/test_integrators.py'],
    'start_acceleration_not_resampled_at_t0': ['tests/analysis/test_integrators.py'],
}


def _holder(copy: Path, file: str, old: str) -> Path | None:
    """The file that holds ``old`` exactly once: the one named, or else the only file of src/
    that does (code moves between modules in a refactor; the bug goes with it)."""
    named = copy / file
    if named.is_file() and named.read_text().count(old) == 1:
        return named
    holders = [p for p in (copy / "src").rglob("*.py") if p.read_text().count(old) == 1]
    return holders[0] if len(holders) == 1 else None


def main(keys: list[str]) -> int:
    survived = 0
    with tempfile.TemporaryDirectory() as tmp:
        copy = Path(tmp)
        shutil.copytree(REPO / "src", copy / "src")
        shutil.copytree(REPO / "urdf_templates", copy / "urdf_templates")
        env = dict(os.environ, PYTHONPATH=str(copy / "src"))
        for key, file, old, new in MUTANTS:
            if keys and key not in keys:
                continue
            path = _holder(copy, file, old)
            if path is None:
                print(f"{key}: the edit no longer applies ({file} or any other file of src/)")
                continue
            text = path.read_text()
            path.write_text(text.replace(old, new))
            try:
                out = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                                      *TESTS[key]], cwd=REPO, env=env, capture_output=True,
                                     text=True)
            finally:
                path.write_text(text)
            failed = re.findall(r"^FAILED (\S+)", out.stdout, re.M)
            if not failed and re.search(r"^ERROR ", out.stdout, re.M):
                # the edit broke the module (it no longer imports): no test judged the bug
                print(f"{key}: the edit breaks the module; re-aim it", flush=True)
                survived += 1
                continue
            survived += not failed
            print(f"{key}: " + (", ".join(failed) if failed else "SURVIVED"), flush=True)
    return 1 if survived else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
