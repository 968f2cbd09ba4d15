"""The house limits a newcomer relies on: a short README that cites both papers, a licence and a citation
file, a pipeline file that fits a read, library modules short enough to hold in one's head, and no run dates
in library code (they belong in commit messages and in the docs generated from bench.json)."""
from __future__ import annotations

import ast
import re

README_BYTES = 12 * 1024
DVC_YAML_LINES = 150
MODULE_LINES = 400
FUNCTION_LINES = 80
LIBRARY = ("pickbench", "stages")


def test_the_readme_is_short_and_cites_both_papers(root):
    readme = (root / "README.md").read_bytes()
    assert len(readme) <= README_BYTES, f"README.md is {len(readme)} bytes, over {README_BYTES}: move depth to docs/"
    text = " ".join(readme.decode().split())
    for title in ("Visually Guided Picking Control of an Omnidirectional Mobile Manipulator",
                  "Reinforcement Learning for Collaborative Robots Pick-and-Place Applications"):
        assert title in text, f"README.md no longer cites the paper {title!r}"
    for name in ("LICENSE", "CITATION.cff"):
        assert (root / name).is_file(), f"{name} is missing"


def test_the_pipeline_file_and_library_modules_stay_short(root):
    lines = len((root / "dvc.yaml").read_text().splitlines())
    assert lines <= DVC_YAML_LINES, f"dvc.yaml has {lines} lines, over {DVC_YAML_LINES}"
    long = {str(path.relative_to(root)): n for folder in LIBRARY for path in (root / folder).rglob("*.py")
            if (n := len(path.read_text().splitlines())) > MODULE_LINES}
    assert not long, f"library modules over {MODULE_LINES} lines: {long}; split them by what each part does"


def test_no_function_of_the_library_or_its_tools_is_over_80_lines(root):
    long = {f"{path.relative_to(root)}:{node.name}": node.end_lineno - node.lineno + 1
            for folder in (*LIBRARY, "tools") for path in sorted((root / folder).rglob("*.py"))
            for node in ast.walk(ast.parse(path.read_text()))
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
            and node.end_lineno - node.lineno + 1 > FUNCTION_LINES}
    assert not long, f"functions over {FUNCTION_LINES} lines: {long}; split them by what each part does"


def test_library_code_carries_no_dates(root):
    date = re.compile(r"\b20\d\d-[01]\d-[0-3]\d\b")
    dated = [f"{path.relative_to(root)}:{i}" for folder in LIBRARY for path in sorted((root / folder).rglob("*.py"))
             for i, line in enumerate(path.read_text().splitlines(), 1) if date.search(line)]
    assert not dated, f"dates in library code (put them in the commit message or docs): {dated}"
