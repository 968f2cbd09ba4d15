"""Shared fixtures: the repository root and a scene of the guide_pick world as committed in conf/."""
from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def paper_params(tmp_path_factory) -> Path:
    """params.yaml composed from conf/ on the committed (paper) profile, in a temporary folder."""
    from pickbench.params import compose

    out = tmp_path_factory.mktemp("params") / "params.yaml"
    compose(ROOT, [], out)
    return out


@pytest.fixture(scope="session")
def world(paper_params):
    from pickbench import config
    from pickbench.sim.guide_pick import world_settings

    return world_settings(config.load(["guide_pick"], paper_params).guide_pick)


@pytest.fixture()
def scene(world):
    from pickbench.sim.guide_pick import GuidePickScene

    s = GuidePickScene(world)
    yield s
    s.close()
