"""Run a Markdown page's code blocks the way a reader would: in order, in one namespace."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def blocks(path: Path, language: str = "python") -> list[str]:
    """The fenced ``language`` blocks of a Markdown page, in order (a block indented under a
    list item counts too)."""
    text = path.read_text(encoding="utf-8")
    found = re.findall(rf"^( *)```{language}\n(.*?)^\1```", text, flags=re.S | re.M)
    return ["\n".join(line[len(indent):] for line in body.splitlines()) for indent, body in found]


def run_python(path: Path) -> dict[str, object]:
    """Execute the page's Python blocks one after the other in one namespace (in the current
    folder: call it in a scratch folder, the blocks write files); returns the namespace."""
    namespace: dict[str, object] = {"__name__": "__docs__"}
    for k, block in enumerate(blocks(path)):
        exec(compile(block, f"{path.name} python block {k}", "exec"), namespace)  # noqa: S102
    return namespace


def cli_lines(path: Path) -> list[list[str]]:
    """The ``flexchain ...`` commands of the page's bash blocks, split as a shell would (comments
    and line continuations removed)."""
    commands = []
    for block in blocks(path, "bash"):
        for line in block.replace("\\\n", " ").splitlines():
            words = shlex.split(line, comments=True)
            if words and words[0] == "flexchain":
                commands.append(words[1:])
    return commands

