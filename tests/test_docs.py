"""The documentation as a user reads it: every guide's code runs as written, the API reference
covers every public name, the pages stay short, and no comment in src/ points to something the
reader does not have."""

from __future__ import annotations

import re
import types
from pathlib import Path

import pytest

import flexchain as fc
from markdown_blocks import REPO, blocks, run_python

DOCS = REPO / "docs"
PAGES = sorted(p for p in DOCS.rglob("*.md") if blocks(p))


@pytest.fixture
def reader(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A scratch folder to run a page in, as if at the repository's root (``examples/`` is
    there); ``Viewer.wait`` (serves until Ctrl-C) returns at once."""
    from flexchain.view.viewer import Viewer

    (tmp_path / "examples").symlink_to(REPO / "examples")     # the pages name the repo's specs
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(Viewer, "wait", lambda self: None)
    return tmp_path


@pytest.mark.parametrize("page", PAGES, ids=[str(p.relative_to(DOCS)) for p in PAGES])
def test_every_python_block_of_a_page_runs_in_order(page: Path, reader: Path) -> None:
    from flexchain.view.viewer import Viewer

    namespace = run_python(page)
    for value in namespace.values():
        if isinstance(value, Viewer):
            value.close()


def test_the_api_reference_has_every_public_name() -> None:
    top = (DOCS / "api" / "flexchain.md").read_text(encoding="utf-8")
    missing = [name for name in fc.__all__ if f"`{name}`" not in top]
    assert not missing, f"docs/api/flexchain.md lacks {missing}"


def test_every_public_subpackage_has_an_api_page_in_the_nav() -> None:
    nav = (REPO / "mkdocs.yml").read_text(encoding="utf-8")
    packages = [name for name in fc.__all__ if isinstance(getattr(fc, name), types.ModuleType)]
    for name in packages + ["analytic", "limits", "cli"]:
        page = DOCS / "api" / f"{name}.md"
        assert f"::: flexchain.{name}" in page.read_text(encoding="utf-8"), name
        assert f"api/{name}.md" in nav, name


@pytest.mark.parametrize(("path", "limit"), [("benchmarks/RESULTS.md", 30_000),
                                             ("docs/testing.md", 15_000)])
def test_reference_pages_stay_short(path: str, limit: int) -> None:
    assert (REPO / path).stat().st_size <= limit


def test_readme_is_a_landing_page() -> None:
    assert len((REPO / "README.md").read_text(encoding="utf-8").splitlines()) <= 250


def test_changelog_covers_every_release_from_0_1_0() -> None:
    text = (REPO / "CHANGELOG.md").read_text(encoding="utf-8")
    assert "## Unreleased" in text and re.search(r"^## \[?0\.1\.0\]?", text, flags=re.M)


#: Words that point at things a reader of the source does not have: the tracker, the work's
#: history, a design file outside the package. "round-off" and "a round rod" are physics.
_UNSEEN = re.compile(r"DESIGN\.md|§|\bissues?\b(?! stack-of-tasks/)|\brounds? \d"
                     r"|\b(?:this|that|last|previous|earlier|next|each|a|the) rounds?\b"
                     r"(?![- ](?:off|rod|column))"
                     r"|\bsessions?\b|\bcampaigns?\b", flags=re.I)


def test_no_source_comment_points_to_what_the_reader_cannot_see() -> None:
    found = []
    for path in sorted((REPO / "src" / "flexchain").rglob("*.py")):
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if _UNSEEN.search(line.replace("warnings flexchain issues", "")):
                found.append(f"{path.relative_to(REPO)}:{number}: {line.strip()}")
    assert not found, "\n".join(found)
