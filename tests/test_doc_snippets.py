"""The docs hold up: every python snippet of README.md and docs/*.md runs (here, or in the test
that :data:`readme_snippets.DEDICATED` names), every "SPEC §n" resolves to a section of
docs/spec.md, and every relative link points at a file of the repository."""

from __future__ import annotations

import ast
import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from readme_snippets import DEDICATED, ROOT, Snippet, code_blocks, doc_files, python_blocks, readme_snippets

GENERIC = [b for b in python_blocks() if b.name not in DEDICATED]


def test_every_python_snippet_is_run_by_a_test() -> None:
    named = readme_snippets()
    for name, test_file in DEDICATED.items():
        assert name in named, f"{test_file} runs the snippet {name!r}, which no doc has"
        assert f'"{name}"' in (ROOT / test_file).read_text(encoding="utf-8"), f"{test_file} does not run {name!r}"
    # Every other python block is a case of test_doc_snippet_runs below.
    dedicated = [b for b in python_blocks() if b.name in DEDICATED]
    assert len(dedicated) + len(GENERIC) == len(python_blocks())
    assert GENERIC, "the docs show no python snippet"
    langs = {b.lang for b in code_blocks()}
    assert langs <= {"python", "sh", "text", "rust", ""}, f"unexpected snippet languages {langs}"


def _imported_modules(code: str) -> set[str]:
    mods: set[str] = set()
    for node in ast.walk(ast.parse(code)):
        if isinstance(node, ast.Import):
            mods |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            mods.add(node.module)
    return mods


@pytest.mark.parametrize("snippet", GENERIC, ids=[b.name or b.where for b in GENERIC])
def test_doc_snippet_runs(snippet: Snippet, tmp_path: Path) -> None:
    for mod in sorted(_imported_modules(snippet.code)):
        top = mod.split(".")[0]
        if top != "hexrun_gym" and importlib.util.find_spec(top) is None:
            pytest.skip(f"{snippet.where} needs {top}, which is not installed")
    script = tmp_path / "snippet.py"
    script.write_text(snippet.code, encoding="utf-8")
    env = {
        **os.environ,
        "MPLBACKEND": "Agg",
        "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
    }
    r = subprocess.run(
        [sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, timeout=600, env=env
    )
    assert r.returncode == 0, f"{snippet.where}:\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"


def test_every_spec_section_cited_exists() -> None:
    spec = (ROOT / "docs" / "spec.md").read_text(encoding="utf-8")
    sections = set(re.findall(r"^## (\d+)\. ", spec, re.MULTILINE))
    cited: dict[str, str] = {}
    for folder in ("crates", "hexrun_gym", "training", "tests", "docs"):
        for path in (ROOT / folder).rglob("*"):
            if path.suffix in (".rs", ".py", ".pyi", ".md") and "target" not in path.parts:
                for n in re.findall(r"SPEC §(\d+)", path.read_text(encoding="utf-8", errors="replace")):
                    cited.setdefault(n, str(path.relative_to(ROOT)))
    for path in (ROOT / "README.md", ROOT / "CHANGELOG.md", ROOT / "CONTRIBUTING.md"):
        for n in re.findall(r"SPEC §(\d+)", path.read_text(encoding="utf-8")):
            cited.setdefault(n, path.name)
    missing = {n: where for n, where in cited.items() if n not in sections}
    assert not missing, f"SPEC sections cited but not in docs/spec.md: {missing}"


def _anchors(path: Path) -> set[str]:
    """The heading anchors of a markdown file, as GitHub makes them."""
    text = _FENCED.sub("", path.read_text(encoding="utf-8"))
    heads = re.findall(r"^#+ (.+)$", text, re.MULTILINE)
    return {re.sub(r"[^\w\- ]", "", h.strip().lower()).replace(" ", "-") for h in heads}


_FENCED = re.compile(r"^```.*?^```$", re.MULTILINE | re.DOTALL)


def test_relative_links_point_at_files_and_headings() -> None:
    link = re.compile(r"\]\(([^)#\s]*)(?:#([^)\s]*))?\)")
    for path in [*doc_files(), ROOT / "CONTRIBUTING.md", ROOT / "CHANGELOG.md"]:
        for target, anchor in link.findall(_FENCED.sub("", path.read_text(encoding="utf-8"))):
            if "://" in target:
                continue
            dest = path.parent / target if target else path
            assert dest.exists(), f"{path.relative_to(ROOT)} links to {target}, which does not exist"
            if anchor and dest.suffix == ".md":
                assert anchor in _anchors(dest), f"{path.relative_to(ROOT)} links to {target}#{anchor}: no such heading"
