"""trunk_cache: a compiled trunk kept on disk gives torch.compile's maps bit for bit, is loaded rather than built
again, is rebuilt when damaged, and refuses inputs it was not built for."""
from __future__ import annotations

import copy
import os
import subprocess
import sys

import numpy as np
import pytest
import torch

from pickbench import trunk_cache
from pickbench.backbones import Trunk

NAME = "mnasnet1_0"  # the quickest trunk to compile (about 7 s, and 15 s to build its library here)


def _trunk(precision: str) -> Trunk:
    return Trunk(NAME, "random", "stride16", precision, 0, compile=True, batch=2)


def _images(count: int = 3) -> np.ndarray:
    return np.random.default_rng(0).integers(0, 256, (count, 64, 64, 3), np.uint8)


def _with_library(trunk: Trunk, library: trunk_cache.Library) -> Trunk:
    """The same trunk, its compiled module replaced by the library: Trunk's own preprocessing, padding and output."""
    packaged = copy.copy(trunk)
    packaged.module = library
    return packaged


def _pointer(tensor: torch.Tensor) -> int:
    return torch.ops.mkldnn.data_ptr(tensor) if tensor.is_mkldnn else tensor.data_ptr()


@pytest.mark.parametrize("precision", ["fp32", "bf16"])
def test_a_trunk_library_gives_torch_compile_s_maps_bit_for_bit(tmp_path, precision):
    trunk, images = _trunk(precision), _images()
    compiled = trunk(images)  # 3 images: a full pass and a padded one
    example = trunk.preprocess(images[:2])
    library, built = trunk_cache.load_or_build(trunk.module._orig_mod, trunk_cache.describe(trunk), example, tmp_path)
    assert built and library.path.parent == tmp_path
    maps = _with_library(trunk, library)(images)
    assert maps.dtype == torch.float32 and maps.shape == compiled.shape
    assert torch.equal(maps, compiled)
    # The weights it runs on sit 64-byte aligned, as torch.compile's do (the runtime's own copy: 16 bytes only).
    constants = library.runner.extract_constants_map(False).values()
    assert constants and all(_pointer(c) % 64 == 0 for c in constants)


LATER_PROCESS = """
import sys
from pathlib import Path
import numpy as np
from pickbench import trunk_cache
from pickbench.backbones import Trunk
folder, out = sys.argv[1:3]
trunk = Trunk("{name}", "random", "stride16", "fp32", 0, compile=False, batch=2)
images = np.random.default_rng(0).integers(0, 256, (3, 64, 64, 3), np.uint8)
example = trunk.preprocess(images[:2])
trunk.module, built = trunk_cache.load_or_build(trunk.module, trunk_cache.describe(trunk), example, Path(folder))
trunk.compiled = True  # pads the last pass to the library's batch, as a compiled trunk does
np.save(out, trunk(images).numpy())
print("built" if built else "loaded")
"""


def test_a_damaged_library_is_rebuilt_a_kept_one_loaded_by_a_later_process_and_other_inputs_refused(tmp_path):
    trunk, images = _trunk("fp32"), _images()
    compiled = trunk(images)
    module, example = trunk.module._orig_mod, trunk.preprocess(images[:2])
    folder = tmp_path / "trunks"
    folder.mkdir()
    # A damaged file where the library belongs (a build never writes there in place: it renames a whole file).
    threads = torch.get_num_threads()
    key = trunk_cache.library_key(trunk_cache.describe(trunk), tuple(example.shape), example.stride(), threads)
    damaged = folder / f"{key}.so"
    damaged.write_bytes(b"not a shared library")
    library, built = trunk_cache.load_or_build(module, trunk_cache.describe(trunk), example, folder)
    assert built and library.path == damaged and torch.equal(_with_library(trunk, library)(images), compiled)
    assert [p.name for p in folder.iterdir()] == [damaged.name]  # no temporary left

    # Another process with the same trunk loads it instead of building, and gets the same maps.
    script = tmp_path / "later.py"
    script.write_text(LATER_PROCESS.format(name=NAME))
    env = {**os.environ, "OMP_NUM_THREADS": str(threads)}  # the library's thread count
    done = subprocess.run([sys.executable, str(script), str(folder), str(tmp_path / "maps.npy")],
                          capture_output=True, text=True, env=env)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["loaded"]
    assert np.array_equal(np.load(tmp_path / "maps.npy"), compiled.numpy())

    # Its code assumes the shape and the layout it was built for.
    with pytest.raises(ValueError, match=r"was built for inputs of shape \(2, 3, 64, 64\)"):
        library(example[:1])
    with pytest.raises(ValueError, match="and strides"):
        library(example.contiguous())


def test_two_processes_building_the_same_library_at_once_both_run_it_whole(tmp_path):
    # As guide_pick's two evaluate workers would, each at its first call: both build, each renames its own
    # whole file into place, and both run it.
    compiled = _trunk("fp32")(_images())
    folder = tmp_path / "trunks"
    script = tmp_path / "later.py"
    script.write_text(LATER_PROCESS.format(name=NAME))
    env = {**os.environ, "OMP_NUM_THREADS": str(torch.get_num_threads())}  # as the maps compared
    runs = [subprocess.Popen([sys.executable, str(script), str(folder), str(tmp_path / f"maps-{i}.npy")],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
            for i in range(2)]
    for run in runs:
        out, err = run.communicate(timeout=600)
        assert run.returncode == 0, err
        assert out.split() in (["built"], ["loaded"])
    for i in range(2):
        assert np.array_equal(np.load(tmp_path / f"maps-{i}.npy"), compiled.numpy())
    assert [p.suffix for p in folder.iterdir()] == [".so"]  # one library, no temporary left


def test_a_library_is_kept_per_trunk_input_threads_torch_and_cpu(monkeypatch):
    describe = {"name": NAME, "layer": "stride16", "precision": "fp32", "fingerprint": "abc"}
    x = torch.zeros(2, 3, 64, 64).contiguous(memory_format=torch.channels_last)
    key = trunk_cache.library_key(describe, tuple(x.shape), x.stride(), 1)
    assert key == trunk_cache.library_key(dict(describe), tuple(x.shape), x.stride(), 1)
    others = [trunk_cache.library_key({**describe, "precision": "bf16"}, tuple(x.shape), x.stride(), 1),
              trunk_cache.library_key({**describe, "fingerprint": "abd"}, tuple(x.shape), x.stride(), 1),
              trunk_cache.library_key(describe, (4, 3, 64, 64), x.stride(), 1),
              trunk_cache.library_key(describe, tuple(x.shape), x.contiguous().stride(), 1),
              trunk_cache.library_key(describe, tuple(x.shape), x.stride(), 2)]
    monkeypatch.setattr(torch, "__version__", "0.0.0")
    others.append(trunk_cache.library_key(describe, tuple(x.shape), x.stride(), 1))
    monkeypatch.undo()
    monkeypatch.setattr("pickbench.backbones.cpu", lambda: ("another CPU", {"avx2"}))
    others.append(trunk_cache.library_key(describe, tuple(x.shape), x.stride(), 1))
    assert len({key, *others}) == len(others) + 1


def test_the_cache_folder_is_the_environment_s_or_the_user_s(monkeypatch, tmp_path):
    monkeypatch.setenv(trunk_cache.CACHE_ENV, str(tmp_path))
    assert trunk_cache.cache_dir() == tmp_path
    monkeypatch.delenv(trunk_cache.CACHE_ENV)
    assert trunk_cache.cache_dir().parts[-3:] == (".cache", "pickbench", "trunks")
