"""Mutation testing of one flexchain module with mutmut, in a scratch copy of the repository.

Not a test module (pytest does not collect it). Usage, from the repository root::

    nice -n 10 .venv/bin/python tools/mutation.py section            # default test files
    nice -n 10 .venv/bin/python tools/mutation.py statics tests/analysis/test_statics.py

It copies the working tree (tracked and untracked, not ignored files) to
``/tmp/flexchain-mutmut/<module>``, writes a ``setup.cfg`` that tells mutmut to mutate only
the module's file (``SOURCES``: ``src/flexchain/<layer>/<file>.py``) and to run only the given test files, runs ``mutmut run`` with one
worker (``FLEXCHAIN_MUTMUT_CHILDREN=<n>`` for more), and prints the score (killed / all mutants that some test executes) and the survivors
(``mutmut show`` gives each one's diff). ``mutmut`` comes with the ``dev`` extra. Results stay in
the scratch folder (``mutants/``), so a second run only re-tests what changed.

``FLEXCHAIN_MUTMUT_TIMEOUT=<seconds>`` stops the run after that long; the summary then counts
the mutants checked so far ("not checked" for the rest).
``FLEXCHAIN_MUTMUT_DIR=<dir>`` puts the scratch copies under ``<dir>`` instead.
``FLEXCHAIN_MUTMUT_RERUN=survived`` clears the results "survived" and "no tests" of an earlier run
in the same scratch folder before running, so that only they (and unchecked mutants) are tested
again, with
the tests as they are now; the killed ones keep their result, which new tests cannot change.
mutmut picks each mutant's tests from its incremental stats, which do not always include a test
added since the first run, so score from a fresh folder; a re-run is a quick check.
``FLEXCHAIN_MUTMUT_SAMPLE=<n>[:<seed>]`` tests a uniform random sample of ``n`` of the module's
mutants (seed 0 unless given) instead of all of them, and scores that sample, with a 95 %
Wilson interval for the score of the whole module: how a module of 2000 mutants, which takes
hours to run in full on two cores, gets an unbiased score in minutes (a time-bounded run is not
a sample: mutmut checks mutants in order of their tests' duration, so what it leaves out is
the slowest code). Mutants of the sample with a result from an earlier run keep it (with
``FLEXCHAIN_MUTMUT_RERUN=survived``, survivors are tested again).
``FLEXCHAIN_MUTMUT_TESTS_REV=<commit>`` replaces the copied ``tests/`` by that commit's (to
score the suite as it was: the "before" of a before-and-after comparison); test files that did not
exist then are left out of the selection.
"""

from __future__ import annotations

import json
import math
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

#: The test files (or single tests) that exercise each module (the physics and file modules of
#: issue 10). mutmut runs, for each mutant, only the selected tests that reach the mutated
#: function, fastest first; a survivor costs all of them, so the selection is the module's
#: own tests, not the whole suite.
DEFAULT_TESTS: dict[str, list[str]] = {
    "section": ["tests/description/test_sections.py", "tests/test_off_defaults.py",
                "tests/io/test_urdf_write.py", "tests/description/test_beam.py"],
    "chain": ["tests/chain/test_chain.py", "tests/test_off_defaults.py", "tests/io/test_urdf_write.py",
              "tests/model/test_dynamics.py", "tests/analysis/test_modes.py",
              "tests/description/test_nonuniform.py",
              "tests/analysis/test_spatial.py::test_spatial_damping_ratio_is_that_of_the_first_mode"],
    "urdf_write": ["tests/io/test_urdf_write.py", "tests/test_off_defaults.py",
                   "tests/description/test_sections.py", "tests/io/test_urdf_read.py"],
    "urdf_read": ["tests/io/test_urdf_read.py", "tests/io/test_urdf_write.py",
                  "tests/test_off_defaults.py", "tests/description/test_beam.py"],
    "statics": ["tests/analysis/test_statics.py", "tests/analysis/test_statics_branches.py",
                "tests/test_off_defaults.py"],
    "dynamics": ["tests/model/test_dynamics.py", "tests/test_off_defaults.py"],
    # tests/analysis/test_simulate.py: the scipy drivers, the default step, the failure reports;
    # the one energy-guard test that makes every implicit step gain energy (0.6 s) reads the
    # refusal's text and hint
    "simulate": ["tests/analysis/test_simulate.py", "tests/analysis/test_integrators.py",
                 "tests/test_off_defaults.py",
                 "tests/analysis/test_energy_guard.py::test_check_that_cannot_be_met_raises_with_what_works"],
    "integrators": ["tests/analysis/test_simulate.py", "tests/analysis/test_integrators.py",
                    "tests/test_off_defaults.py"],
    # tests/cli/test_cli.py runs the CLI in subprocesses, which mutmut's trampolines cannot see;
    # test_cli_numbers.py, test_cli_bending.py and test_cli_inprocess.py (export, splice,
    # attach) call cli.main in-process (0.1-0.7 s a test)
    "cli": ["tests/cli/test_cli_inprocess.py", "tests/cli/test_cli_numbers.py",
            "tests/cli/test_cli_bending.py"],
    "view": ["tests/view/test_view.py", "tests/view/test_view_overlays.py"],
    "mjcf": ["tests/export/test_export.py", "tests/export/test_export_physics.py"],
    "sdf": ["tests/export/test_export.py", "tests/export/test_export_physics.py",
            "tests/export/test_gazebo_mass.py"],
    "tree": ["tests/export/test_export.py", "tests/export/test_export_physics.py",
             "tests/export/test_gazebo_mass.py"],
    "point_mass": ["tests/export/test_gazebo_mass.py", "tests/export/test_export_physics.py"],
    "mount": ["tests/robots/test_robot.py", "tests/robots/test_robot_mass_properties.py",
              "tests/robots/test_robot_splice_geometry.py"],
    "arm": ["tests/description/test_arm.py", "tests/description/test_arm_mass_properties.py"],
    "chain_arm": ["tests/description/test_arm.py", "tests/description/test_arm_mass_properties.py"],
    "spec": ["tests/io/test_spec_materials.py", "tests/description/test_beam.py",
             "tests/description/test_arm.py"],
    "load_frame": ["tests/analysis/test_load_frame_beam_theory.py", "tests/robots/test_robot.py"],
}

#: Where each module's source lives, under src/flexchain/.
SOURCES: dict[str, str] = {
    "section": "description/section", "chain": "chain/chain", "urdf_write": "io/urdf_write",
    "urdf_read": "io/urdf_read", "statics": "analysis/statics", "dynamics": "model/dynamics",
    "simulate": "analysis/simulate", "integrators": "analysis/integrators", "cli": "cli/main",
    "view": "view/viewer", "mjcf": "export/mjcf", "sdf": "export/sdf", "tree": "chain/tree",
    "point_mass": "chain/point_mass", "mount": "robots/mount", "arm": "description/arm",
    "chain_arm": "chain/arm", "spec": "io/spec", "load_frame": "analysis/load_frame",
}

#: Slow tests left out of a module's run (by default selection only): each adds no kill there,
#: because faster tests in the selection reach the same code of that module. The explicit
#: follower run (7 s, the slowest test of these files) goes through the same statics, chain,
#: dynamics and URDF code as its radau/newmark/bdf/implicit siblings (0.2-0.4 s each); it stays
#: in the integrator modules' runs, where its integrator is the code under test.
_EXPLICIT_FOLLOWER = ("tests/test_off_defaults.py::"
                      "test_follower_load_in_a_damped_run_settles_on_the_follower_equilibrium[explicit]")
DEFAULT_DESELECT: dict[str, list[str]] = {
    module: [_EXPLICIT_FOLLOWER]
    for module in ("section", "chain", "urdf_write", "urdf_read", "statics", "dynamics")
}
#: For ``simulate`` (the integrator drivers), the 200-segment cases of three parametrized
#: tests (1.8-4 s each) run the same code of simulate.py as their 50-segment siblings
#: (0.2-1.2 s), and the explicit follower run (6.7 s) puts its tip wrench through the same
#: ``_accel`` as the explicit and scipy tests left in (a sample run without it still killed
#: ``inputs.wrench(...)`` -> ``None`` there): leaving these four out halves what a survivor
#: costs (29 s -> 14 s for the three files).
DEFAULT_DESELECT["simulate"] = [
    _EXPLICIT_FOLLOWER,
    "tests/analysis/test_integrators.py::test_release_under_gravity_accuracy_energy_and_cost[200]",
    "tests/analysis/test_integrators.py::test_random_start_does_not_gain_energy[200]",
    "tests/analysis/test_simulate.py::test_implicit_far_above_the_explicit_limit[200-None]",
]

COPY_SKIP = {".venv", "mutants", ".hypothesis", ".pytest_cache", "__pycache__"}


def _copy_tree(target: Path) -> None:
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=REPO, check=True,
                           capture_output=True, text=True).stdout.splitlines()
    for rel in files:
        if any(part in COPY_SKIP for part in Path(rel).parts):
            continue
        src, dst = REPO / rel, target / rel
        if src.is_file():
            dst.parent.mkdir(parents=True, exist_ok=True)
            if not dst.exists() or dst.read_bytes() != src.read_bytes():
                shutil.copy2(src, dst)


def _setup_cfg(module: str, tests: list[str], deselect: list[str]) -> str:
    lines = ["[mutmut]", "source_paths = src/flexchain",
             f"only_mutate = src/flexchain/{SOURCES.get(module, module)}.py",
             "pytest_add_cli_args_test_selection ="] + [f"    {t}" for t in tests] + [
             "pytest_add_cli_args =", "    -p", "    no:cacheprovider", "    -x",
             # measures the memory of a child process, which reads 0 under mutmut's runner
             "    --deselect", "    tests/io/test_urdf_read.py::test_memory_estimate_matches_measurement"]
    for nodeid in deselect:
        lines += ["    --deselect", f"    {nodeid}"]
    lines += ["also_copy =", "    urdf_templates", "    examples", "    README.md", "    docs",
              "    .ci", "    benchmarks"]
    return "\n".join(lines) + "\n"


def _meta(work: Path, module: str) -> Path:
    return work / "mutants" / "src" / "flexchain" / f"{SOURCES.get(module, module)}.py.meta"


def wilson_interval(killed: int, tested: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a proportion ``killed / tested`` (a sample's score)."""
    if tested == 0:
        return (float("nan"), float("nan"))
    p = killed / tested
    centre = (p + z * z / (2 * tested)) / (1 + z * z / tested)
    half = z * math.sqrt(p * (1 - p) / tested + z * z / (4 * tested * tested)) / (1 + z * z / tested)
    return (centre - half, centre + half)


def summarize(work: Path, module: str, only: list[str] | None = None) -> dict:
    """Counts per status and the survivors, from mutmut's .meta file of the module.

    ``only``: the names of a sample; the counts and the score are then the sample's.
    """
    data = json.loads(_meta(work, module).read_text())
    codes = data["exit_code_by_key"]
    if only is not None:
        codes = {k: codes.get(k) for k in only}
    status = {1: "killed", 3: "killed", 0: "survived", 33: "no tests", 5: "no tests",
              36: "timeout", 24: "timeout", -24: "timeout", 152: "timeout", 255: "timeout",
              None: "not checked", 34: "skipped"}
    names = {k: status.get(v, "suspicious") for k, v in codes.items()}
    counts = Counter(names.values())
    tested = counts["killed"] + counts["survived"] + counts["timeout"] + counts["suspicious"]
    killed = counts["killed"] + counts["timeout"]
    return {"module": module, "counts": dict(counts), "tested": tested, "killed": killed,
            "score": killed / tested if tested else float("nan"),
            "score_95": wilson_interval(killed, tested),
            "survivors": sorted(k for k, s in names.items() if s == "survived"),
            "no_tests": sorted(k for k, s in names.items() if s == "no tests")}


def _old_tests(work: Path, rev: str) -> None:
    shutil.rmtree(work / "tests", ignore_errors=True)
    archive = subprocess.run(["git", "archive", rev, "tests"], cwd=REPO, check=True,
                             capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(work)], input=archive, check=True)


def _clear_survivors(work: Path, module: str) -> None:
    meta = _meta(work, module)
    if not meta.is_file():
        return
    data = json.loads(meta.read_text())
    codes = data["exit_code_by_key"]
    for key, code in codes.items():
        if code in (0, 33, 5):                       # survived, no tests
            codes[key] = None
    meta.write_text(json.dumps(data, indent=4))


def main(argv: list[str]) -> int:
    module, tests = argv[0], argv[1:] or DEFAULT_TESTS[argv[0]]
    deselect = [] if argv[1:] else DEFAULT_DESELECT.get(module, [])
    rev = os.environ.get("FLEXCHAIN_MUTMUT_TESTS_REV")
    name = module if not rev else f"{module}-tests-{rev[:7]}"
    work = Path(os.environ.get("FLEXCHAIN_MUTMUT_DIR", "/tmp/flexchain-mutmut")) / name
    work.mkdir(parents=True, exist_ok=True)
    _copy_tree(work)
    if rev:
        _old_tests(work, rev)
        tests = [t for t in tests if (work / t.split("::")[0]).is_file()]
    (work / "setup.cfg").write_text(_setup_cfg(module, tests, deselect))
    if os.environ.get("FLEXCHAIN_MUTMUT_RERUN") == "survived":
        _clear_survivors(work, module)
    mutmut = Path(sys.executable).with_name("mutmut")
    env = dict(os.environ, PYTHONPATH="", HYPOTHESIS_PROFILE="ci")
    limit = float(os.environ.get("FLEXCHAIN_MUTMUT_TIMEOUT", "0")) or None
    children = os.environ.get("FLEXCHAIN_MUTMUT_CHILDREN", "1")
    command = [str(mutmut), "run", "--max-children", children]
    sample = None
    if os.environ.get("FLEXCHAIN_MUTMUT_SAMPLE"):
        size, _, seed = os.environ["FLEXCHAIN_MUTMUT_SAMPLE"].partition(":")
        # generates the mutants (again, if the code changed) and the test statistics, then stops
        # on the name that matches no mutant
        subprocess.run(command + ["flexchain-generate-only"], cwd=work, env=env,
                       capture_output=True)
        keys = sorted(json.loads(_meta(work, module).read_text())["exit_code_by_key"])
        sample = random.Random(int(seed or 0)).sample(keys, min(int(size), len(keys)))
        (work / "sample.json").write_text(json.dumps(sample, indent=1))
        codes = json.loads(_meta(work, module).read_text())["exit_code_by_key"]
        command += [k for k in sample if codes[k] is None]
    started = time.monotonic()
    if sample is None or len(command) > 4:
        proc = subprocess.Popen(command, cwd=work, env=env, start_new_session=True)
        try:
            proc.wait(timeout=limit)
        except subprocess.TimeoutExpired:      # a partial run: the summary counts what was checked
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait()
    summary = summarize(work, module, only=sample)
    summary["sample"] = len(sample) if sample is not None else "all"
    summary["wall_time_s"] = round(time.monotonic() - started)
    summary["tests"] = tests
    summary["deselected"] = deselect
    summary["tests_rev"] = rev or "working tree"
    (work / "summary.json").write_text(json.dumps(summary, indent=1))
    print(json.dumps({k: v for k, v in summary.items() if k != "no_tests"}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
