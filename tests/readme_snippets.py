"""The README's code snippets, by name, so the tests run what the README shows (one home).

A snippet is a fenced ``python`` (or ``sh``: a command line) block right below a line
``<!-- snippet: NAME -->``.
"""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"
_SNIPPET = re.compile(r"^<!-- snippet: ([\w-]+) -->\n```(?:python|sh)\n(.*?)^```$", re.MULTILINE | re.DOTALL)


def readme_snippets() -> dict[str, str]:
    """Every snippet of the README: name → code."""
    found: dict[str, str] = {}
    for name, code in _SNIPPET.findall(README.read_text(encoding="utf-8")):
        assert name not in found, f"README: two snippets named {name!r}"
        found[name] = code
    return found


def readme_snippet(name: str) -> str:
    """The code of the README's snippet ``name`` (AssertionError if there is none)."""
    snippets = readme_snippets()
    assert name in snippets, f"README has no snippet {name!r} (has {sorted(snippets)})"
    return snippets[name]
