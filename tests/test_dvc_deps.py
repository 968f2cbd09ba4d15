"""dvc.yaml lists, for every stage, exactly the project's code that the stage imports.

A module missing from a stage's deps would leave its results stale after an edit; one listed but not imported
reruns the stage for nothing. The imports are read statically: the stage's entry point (stages/<stage>.py,
without the functions named after another task family: stages/demos.py) and, from there, every import of
every module it reaches, those inside functions included.
"""
from __future__ import annotations

import ast
from pathlib import Path

from dvc.repo import Repo

from conftest import ROOT

from pickbench.config import FAMILY

PACKAGES = ("pickbench", "stages")


def module_file(name: str) -> Path | None:
    path = ROOT.joinpath(*name.split("."))
    if (path / "__init__.py").exists():
        return path / "__init__.py"
    return path.with_suffix(".py") if path.with_suffix(".py").exists() else None


def imported_modules(tree: ast.AST) -> set[str]:
    """The project's modules an AST imports (for `from a import b`, both a and a.b; a.b counts where it is a module)."""
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            names |= {node.module} | {f"{node.module}.{alias.name}" for alias in node.names}
    return {n for n in names if n.split(".")[0] in PACKAGES and module_file(n)}


def entry_imports(path: Path, family: str | None) -> set[str]:
    """An entry point's imports, leaving out the functions of the other task families."""
    tree = ast.parse(path.read_text())
    others = set(FAMILY.values()) - {family}
    tree.body = [node for node in tree.body if not (isinstance(node, ast.FunctionDef) and node.name in others)]
    return imported_modules(tree)


def closure(stage: str, family: str | None) -> set[str]:
    """Repo-relative paths of the code a stage runs, package __init__ files left out (checked empty below)."""
    entry = ROOT / "stages" / f"{stage}.py"
    files, todo = {entry}, [module_file(m) for m in entry_imports(entry, family)]
    while todo:
        path = todo.pop()
        if path in files:
            continue
        files.add(path)
        todo += [module_file(m) for m in imported_modules(ast.parse(path.read_text()))]
    return {str(p.relative_to(ROOT)) for p in files if p.name != "__init__.py"}


def stage_family(name: str) -> tuple[str, str | None]:
    """'train@cobot_grasp_hard-vgg16' -> ('train', 'cobot_grasp'); 'report' -> ('report', None)."""
    stage, _, key = name.partition("@")
    return stage, FAMILY[key.split("-")[0]] if key else None


def test_package_inits_hold_no_code():
    for init in ROOT.glob("*/**/__init__.py"):
        if init.parts[len(ROOT.parts)] in PACKAGES:
            body = ast.parse(init.read_text()).body
            assert all(isinstance(n, ast.Expr) and isinstance(n.value, ast.Constant) for n in body), \
                f"{init} holds code: the deps check leaves __init__ files out"


def test_every_stage_lists_exactly_the_code_it_imports():
    problems = []
    with Repo(str(ROOT)) as repo:
        stages = list(repo.index.stages)
    assert len(stages) > 10
    for stage in stages:
        kind, family = stage_family(stage.name)
        listed = {d.def_path for d in stage.deps if d.def_path.endswith(".py")}
        imported = closure(kind, family)
        if listed != imported:
            problems.append(f"{stage.addressing}: imported but not in deps {sorted(imported - listed)}, "
                            f"in deps but not imported {sorted(listed - imported)}")
    assert not problems, "dvc.yaml deps differ from the stages' imports:\n" + "\n".join(problems)
