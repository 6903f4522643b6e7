"""The README's two set-up commands exist, and CI runs the test command verbatim, then the
linters and the documentation build."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from markdown_blocks import blocks, cli_lines, run_python

REPO = Path(__file__).resolve().parents[1]


def _commands() -> list[str]:
    text = (REPO / "README.md").read_text(encoding="utf-8")
    head = text[: text.index("## Use it")]
    return re.findall(r"```bash\n(.+?)\n```", head, flags=re.S)


def test_readme_has_exactly_two_setup_commands() -> None:
    commands = _commands()
    assert len(commands) == 2
    assert "examples/paper_arm.py" in commands[0]
    assert "pytest" in commands[1]


def test_ci_runs_the_readme_test_command_verbatim() -> None:
    ci = (REPO / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    assert _commands()[1] in ci


# -- .ci/run, executed with stubs: what it really runs, in what order, with what environment -------
_STUB = """#!/usr/bin/env bash
# Records how it was called, then behaves just enough like the real program.
printf '%s\\t%s\\t%s\\t%s\\n' "$(basename "$0")" "$*" "${CI-<unset>}" "${PYTEST_ADDOPTS-<unset>}" >> "$LOG"
name="$(basename "$0")"
if [ "$name" = python3.11 ] && [ "$1" = -m ] && [ "$2" = venv ]; then
  mkdir -p "$3/bin"
  for tool in pip python ruff mypy mkdocs; do cp "$0" "$3/bin/$tool"; done
fi
if [ "$name" = python ] && [ "$2" = pytest ]; then exit "$PYTEST_STATUS"; fi
if [ "$name" = ruff ]; then exit "$RUFF_STATUS"; fi
if [ "$name" = mypy ]; then exit "$MYPY_STATUS"; fi
if [ "$name" = mkdocs ]; then exit "$MKDOCS_STATUS"; fi
exit 0
"""


def _run_ci(tmp_path: Path, pytest_status: int, tools: bool = True, ruff_status: int = 0,
            mypy_status: int = 0, mkdocs_status: int = 0) -> tuple[int, list[list[str]]]:
    """Run a copy of .ci/run with stubbed programs only on PATH; returns (status, calls)."""
    import shutil
    import subprocess

    copy = tmp_path / "repo"
    (copy / ".ci").mkdir(parents=True)
    (copy / ".ci" / "run").write_text((REPO / ".ci" / "run").read_text(encoding="utf-8"))
    stubs = tmp_path / "stubs"
    stubs.mkdir()
    for name in ("python3.11", "apt-get") + (("check_urdf", "chromium", "ign") if tools else ()):
        (stubs / name).write_text(_STUB)
        (stubs / name).chmod(0o755)
    for util in ("bash", "dirname", "basename", "cp", "mkdir"):   # what the script and stubs use
        (stubs / util).symlink_to(shutil.which(util))
    log = tmp_path / "log.tsv"
    env = {"PATH": str(stubs), "LOG": str(log), "PYTEST_STATUS": str(pytest_status),
           "RUFF_STATUS": str(ruff_status), "MYPY_STATUS": str(mypy_status),
           "MKDOCS_STATUS": str(mkdocs_status), "HOME": str(tmp_path)}
    out = subprocess.run([shutil.which("bash"), str(copy / ".ci" / "run")], env=env,
                         capture_output=True, text=True, timeout=60, cwd=tmp_path)
    calls = [line.split("\t") for line in log.read_text().splitlines()] if log.exists() else []
    return out.returncode, calls


@pytest.mark.slow
def test_ci_script_runs_the_readme_command_then_the_linters_with_ci_set(tmp_path: Path) -> None:
    status, calls = _run_ci(tmp_path, 0)
    assert status == 0
    # tools present: the `ign sdf` probe, then no apt
    assert [c[0] for c in calls] == ["ign", "python3.11", "pip", "python", "ruff", "mypy", "pip",
                                     "mkdocs"]
    assert calls[0][1] == "sdf --help"
    python, pip, pytest_call, ruff, mypy, docs_pip, mkdocs = calls[1:]
    assert python[1] == "-m venv .venv" and pip[1] == "install -c constraints.txt .[test]"
    # the README's command ends with pytest with no arguments (no deselection), no
    # PYTEST_ADDOPTS, under CI=true although the caller did not set it
    assert pytest_call == ["python", "-m pytest", "true", "<unset>"]
    # then the linters, from the venv, with pyproject.toml's settings (mypy: its `files`)
    assert ruff[1] == "check src" and mypy[1] == ""
    # then the documentation site, from the pinned docs extra, failing on any warning
    assert docs_pip[1] == "install -c constraints.txt .[docs]" and mkdocs[1] == "build --strict"
    assert all(call[2] == "true" for call in calls)


@pytest.mark.slow
def test_ci_script_exit_status_is_the_test_run(tmp_path: Path) -> None:
    # A failing test run fails the script: nothing after the test command hides its status.
    status, calls = _run_ci(tmp_path, 3)
    assert status == 3 and calls[-1][:2] == ["python", "-m pytest"]


@pytest.mark.slow
@pytest.mark.parametrize(("ruff_status", "mypy_status", "mkdocs_status", "last"),
                         [(1, 0, 0, "ruff"), (0, 2, 0, "mypy"), (0, 0, 1, "mkdocs")])
def test_ci_script_fails_on_a_lint_finding_or_a_docs_warning(
        tmp_path: Path, ruff_status: int, mypy_status: int, mkdocs_status: int,
        last: str) -> None:
    status, calls = _run_ci(tmp_path, 0, ruff_status=ruff_status, mypy_status=mypy_status,
                            mkdocs_status=mkdocs_status)
    assert status == max(ruff_status, mypy_status, mkdocs_status) and calls[-1][0] == last


@pytest.mark.slow
def test_ci_script_installs_missing_tools(tmp_path: Path) -> None:
    status, calls = _run_ci(tmp_path, 0, tools=False)
    assert status == 0
    assert calls[0][:2] == ["apt-get", "update -qq"]
    assert calls[1][:2] == ["apt-get", "install -y -qq liburdfdom-tools chromium libsdformat-dev ignition-tools"]
    assert [c[:2] for c in calls[-5:]] == [
        ["python", "-m pytest"], ["ruff", "check src"], ["mypy", ""],
        ["pip", "install -c constraints.txt .[docs]"], ["mkdocs", "build --strict"]]


def test_every_python_block_of_the_readme_runs_in_order(tmp_path: Path,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    """The README's Python blocks, run as written, one after the other in one namespace (in a
    scratch folder: they write files). ``Viewer.wait`` serves until Ctrl-C by design, so it
    returns at once here."""
    from flexchain.view.viewer import Viewer

    assert blocks(REPO / "README.md")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(Viewer, "wait", lambda self: None)
    namespace = run_python(REPO / "README.md")
    for value in namespace.values():
        if isinstance(value, Viewer):
            value.close()


@pytest.mark.parametrize("page", ["README.md", "docs/guides/cli.md"])
def test_every_command_line_of_a_page_runs(page: str, tmp_path: Path,
                                           monkeypatch: pytest.MonkeyPatch) -> None:
    """The ``flexchain ...`` lines of the page's bash blocks, in order, in one scratch folder
    with the repository's ``examples/`` (in-process: ``flexchain.cli.main.main``)."""
    from flexchain.cli.main import main

    commands = cli_lines(REPO / page)
    assert commands
    (tmp_path / "examples").symlink_to(REPO / "examples")
    monkeypatch.chdir(tmp_path)
    for argv in commands:
        assert main(argv) == 0, argv
