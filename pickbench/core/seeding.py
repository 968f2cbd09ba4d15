"""Every random draw comes from a generator seeded from (seed, stage, task, index[, training seed]): never global
state.

The stage and task names enter the seed as fixed numbers (a CRC of the name), so the evaluation's trials can
never draw the same stream as a demonstration, whatever the seeds in params. A training seed (train.seeds), where
given, is one more number: each of a pair's trainings, and the trials of its head, draw streams of their own.
"""
from __future__ import annotations

import contextlib
import zlib

import numpy as np
import torch


def _code(name: str) -> int:
    return zlib.crc32(name.encode())


def sequence(seed: int, stage: str, task: str, index: int = 0, run: int | None = None) -> np.random.SeedSequence:
    """`run`: the training seed, for the draws of one training (initialisation, data order) and its trials."""
    return np.random.SeedSequence([int(seed), _code(stage), _code(task), int(index)]
                                  + ([] if run is None else [int(run)]))


def rng(seed: int, stage: str, task: str, index: int = 0, run: int | None = None) -> np.random.Generator:
    """The generator for one episode (or one trial, or one model) of a stage."""
    return np.random.default_rng(sequence(seed, stage, task, index, run))


def torch_seed(seed: int, stage: str, task: str, index: int = 0, run: int | None = None) -> int:
    return int(sequence(seed, stage, task, index, run).generate_state(1, dtype=np.uint32)[0])


def torch_generator(seed: int, stage: str, task: str, index: int = 0, run: int | None = None) -> torch.Generator:
    return torch.Generator().manual_seed(torch_seed(seed, stage, task, index, run))


@contextlib.contextmanager
def torch_init(seed: int):
    """Seed torch's global generator for code that only draws from it (module constructors), then restore it."""
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        yield
