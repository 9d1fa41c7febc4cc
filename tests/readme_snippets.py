"""The code snippets of README.md and docs/*.md, so the tests run what the docs show (one home).

A named snippet is a fenced ``python`` (or ``sh``: a command line) block right below a line
``<!-- snippet: NAME -->``; names are unique across the files. :data:`DEDICATED` names the
snippets that a test of their own runs (with the library they need, checking their output);
``tests/test_doc_snippets.py`` runs every other ``python`` block, named or not, as a script.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
_FENCE = re.compile(r"^```(\w*)\n(.*?)^```$", re.MULTILINE | re.DOTALL)
_NAME = re.compile(r"<!-- snippet: ([\w-]+) -->\n\Z")

#: Snippets that a test of their own runs: name → that test's file (relative to the root).
DEDICATED = {
    "sb3": "tests/test_integrations.py",
    "torchrl": "tests/test_integrations.py",
    "skrl": "tests/test_integrations.py",
    "cleanrl": "tests/test_integrations.py",
    "rllib": "tests/test_rllib.py",
    "tune": "tests/test_ray_tune.py",
}


@dataclass(frozen=True)
class Snippet:
    """A fenced code block of a doc: its file, first line, language, name (or None) and code."""

    path: Path
    line: int
    lang: str
    name: str | None
    code: str

    @property
    def where(self) -> str:
        return f"{self.path.relative_to(ROOT)}:{self.line}"


def doc_files() -> list[Path]:
    """README.md and every docs/*.md, in a fixed order."""
    return [README, *sorted((ROOT / "docs").glob("*.md"))]


def code_blocks() -> list[Snippet]:
    """Every fenced block of :func:`doc_files`, named or not."""
    blocks: list[Snippet] = []
    for path in doc_files():
        text = path.read_text(encoding="utf-8")
        for m in _FENCE.finditer(text):
            before = text[: m.start()]
            name = _NAME.search(before)
            blocks.append(
                Snippet(path, before.count("\n") + 1, m.group(1), name.group(1) if name else None, m.group(2))
            )
    return blocks


def python_blocks() -> list[Snippet]:
    """Every ``python`` block of the docs."""
    return [b for b in code_blocks() if b.lang == "python"]


def readme_snippets() -> dict[str, str]:
    """Every named ``python`` or ``sh`` snippet of README.md and docs/*.md: name → code."""
    found: dict[str, Snippet] = {}
    for b in code_blocks():
        if b.name is None or b.lang not in ("python", "sh"):
            continue
        assert b.name not in found, f"two snippets named {b.name!r}: {found[b.name].where} and {b.where}"
        found[b.name] = b
    return {name: b.code for name, b in found.items()}


def readme_snippet(name: str) -> str:
    """The code of the snippet ``name`` (AssertionError if the docs have none)."""
    snippets = readme_snippets()
    assert name in snippets, f"the docs have no snippet {name!r} (they have {sorted(snippets)})"
    return snippets[name]
