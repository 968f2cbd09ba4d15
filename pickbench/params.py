"""Compose params.yaml from conf/ exactly as `dvc exp run` does (dvc's own Hydra composition).

    python -m pickbench.params [override ...]      e.g.  profile=tiny  train.guide_pick.lr=0.01
"""
from __future__ import annotations

import sys
from pathlib import Path


def compose(root: Path, overrides: list[str], output: Path) -> None:
    from dvc.utils.hydra import compose_and_dump

    compose_and_dump(output, str((root / "conf").resolve()), None, "config", str(root), overrides)


def main(argv: list[str]) -> None:
    root = Path.cwd()
    compose(root, argv, root / "params.yaml")
    print(f"params.yaml composed from conf/{' with ' + ' '.join(argv) if argv else ''}")


if __name__ == "__main__":
    main(sys.argv[1:])
