"""trunk_cache: a compiled trunk runs a library kept on disk that gives torch.compile's maps bit for bit, is loaded
rather than built again by later processes, is rebuilt when damaged, and refuses inputs it was not built for.
(conftest points the cache at the test session's own folder.)"""
from __future__ import annotations

import importlib.metadata
import os
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import torch

from pickbench.vision import backbones, trunk_cache
from pickbench.vision.backbones import Trunk

NAME = "mnasnet1_0"  # the quickest trunk to compile (about 7 s, and 15 s to build its library here)


def _trunk(precision: str, on_disk: bool = True, name: str = NAME) -> Trunk:
    weights = "auto" if name == "pixels" else "random"  # the control has no weights
    return Trunk(name, weights, "stride16", precision, 0, compile=True, batch=2, on_disk=on_disk)


def _images(count: int = 3) -> np.ndarray:
    return np.random.default_rng(0).integers(0, 256, (count, 64, 64, 3), np.uint8)


def _pointer(tensor: torch.Tensor) -> int:
    return torch.ops.mkldnn.data_ptr(tensor) if tensor.is_mkldnn else tensor.data_ptr()


def _file(folder) -> tuple[str, int]:
    """The one library in `folder`: its name and inode (a rebuild renames a new file in; a load only refreshes
    its modification time)."""
    [path] = folder.iterdir()
    return path.name, path.stat().st_ino


@pytest.mark.parametrize("name, precision", [(NAME, "fp32"), (NAME, "bf16"), ("pixels", "fp32")])
def test_a_compiled_trunk_runs_a_library_with_torch_compile_s_maps_bit_for_bit(tmp_path, monkeypatch, name,
                                                                              precision):
    monkeypatch.setenv(trunk_cache.CACHE_ENV, str(tmp_path))
    trunk, images = _trunk(precision, name=name), _images()
    maps = trunk(images)  # 3 images: a full pass and a padded one
    compiled = _trunk(precision, on_disk=False, name=name)(images)
    assert maps.dtype == torch.float32 and maps.shape == compiled.shape
    assert torch.equal(maps, compiled)
    assert [p.suffix for p in tmp_path.iterdir()] == [".so"]  # one input shape, one library
    # The weights it runs on sit 64-byte aligned, as torch.compile's do (the runtime's own copy: 16 bytes only).
    constants = trunk.library(trunk.preprocess(images[:2])).runner.extract_constants_map(False).values()
    assert all(_pointer(c) % 64 == 0 for c in constants)
    assert constants or name == "pixels"  # the control has no weights


LATER_PROCESS = """
import os, sys, time
from pathlib import Path
import numpy as np
from pickbench.vision import trunk_cache
from pickbench.vision.backbones import Trunk
trunk = Trunk("{name}", "random", "stride16", "fp32", 0, compile=True, batch=2)
images = np.random.default_rng(0).integers(0, 256, (3, 64, 64, 3), np.uint8)
if len(sys.argv) > 2:  # a meeting folder and a count: build only once that many processes have found it missing
    meeting, count, build = Path(sys.argv[2]), int(sys.argv[3]), trunk_cache.build
    def meet_then_build(*args):
        (meeting / str(os.getpid())).touch()
        deadline = time.monotonic() + 300
        while len(list(meeting.iterdir())) < count:
            assert time.monotonic() < deadline, "the other process never came to build"
            time.sleep(0.05)
        print("building", flush=True)
        build(*args)
    trunk_cache.build = meet_then_build
np.save(sys.argv[1], trunk(images).numpy())
"""


def _later_process(tmp_path, folder, out: str, meeting: tuple[Path, int] | None = None) -> subprocess.Popen:
    """A process running the same compiled trunk as a stage does, with the cache at `folder`, at this process's
    thread count (the library's); with `meeting` (a folder, a count), its build waits for that many processes'."""
    script = tmp_path / "later.py"
    script.write_text(LATER_PROCESS.format(name=NAME))
    env = {**os.environ, trunk_cache.CACHE_ENV: str(folder), "OMP_NUM_THREADS": str(torch.get_num_threads())}
    meet = [str(meeting[0]), str(meeting[1])] if meeting else []
    return subprocess.Popen([sys.executable, str(script), str(tmp_path / out), *meet], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)


def test_a_damaged_library_is_rebuilt_a_kept_one_loaded_by_a_later_process_and_other_inputs_refused(tmp_path):
    trunk, images = _trunk("fp32"), _images()
    compiled = _trunk("fp32", on_disk=False)(images)
    example = trunk.preprocess(images[:2])
    folder = tmp_path / "trunks"
    folder.mkdir()
    # A damaged file where the library belongs (a build never writes there in place: it renames a whole file).
    key = trunk_cache.library_key(trunk.identity(), tuple(example.shape), example.stride(), torch.get_num_threads())
    damaged = folder / f"{key}.so"
    damaged.write_bytes(b"not a shared library")
    library = trunk.library(example, folder)
    assert library.path == damaged and damaged.stat().st_size > 1000
    assert torch.equal(trunk(images), compiled)
    kept = _file(folder)  # and no temporary left

    # Another process with the same trunk loads it instead of building, and gets the same maps.
    later = _later_process(tmp_path, folder, "maps.npy")
    _, err = later.communicate(timeout=600)
    assert later.returncode == 0, err
    assert _file(folder) == kept
    assert np.array_equal(np.load(tmp_path / "maps.npy"), compiled.numpy())

    # Its code assumes the shape and the layout it was built for.
    with pytest.raises(ValueError, match=r"was built for inputs of shape \(2, 3, 64, 64\)"):
        library(example[:1])
    with pytest.raises(ValueError, match="and strides"):
        library(example.contiguous())


def test_two_processes_building_the_same_library_at_once_both_run_it_whole(tmp_path):
    # As two evaluate workers would, each at its first call: both build, each renames its own whole file into
    # place, and both run it.
    compiled = _trunk("fp32", on_disk=False)(_images())
    folder, meeting = tmp_path / "trunks", tmp_path / "meeting"
    meeting.mkdir()
    # Each starts its build only once both have found the library missing, so the two builds overlap.
    runs = [_later_process(tmp_path, folder, f"maps-{i}.npy", (meeting, 2)) for i in range(2)]
    for run in runs:
        out, err = run.communicate(timeout=600)
        assert run.returncode == 0, err
        assert "building" in out
    for i in range(2):
        assert np.array_equal(np.load(tmp_path / f"maps-{i}.npy"), compiled.numpy())
    assert [p.suffix for p in folder.iterdir()] == [".so"]  # one library, no temporary left


def test_guide_pick_s_evaluation_builds_its_workers_library_before_starting_them(tmp_path, monkeypatch):
    from pickbench.tasks.guide_pick.evaluate import PolicySpec

    monkeypatch.setenv(trunk_cache.CACHE_ENV, str(tmp_path))
    features = SimpleNamespace(layer="stride16", precision="fp32", compile=True, trunk_batch=0, device="cpu")
    spec = PolicySpec(NAME, "random", features, 0, stats=None, checkpoints=None)
    threads = torch.get_num_threads()
    spec.prepare(64)
    assert torch.get_num_threads() == threads
    kept = _file(tmp_path)
    # What a worker (one thread, batch 2) then finds: the same library, loaded, not built again.
    torch.set_num_threads(1)
    try:
        trunk = spec.trunk()
        _, built = trunk_cache.load_or_build(trunk.module, trunk.identity(), trunk.preprocess(_images(2)))
    finally:
        torch.set_num_threads(threads)
    assert not built and _file(tmp_path) == kept
    # An eager trunk has no library to build.
    eager = PolicySpec(NAME, "random", SimpleNamespace(**{**vars(features), "compile": False}), 0, None, None)
    eager.prepare(64)
    assert _file(tmp_path) == kept
    # Nor do the VGGs in fp32, eager whatever features.compile says: known before their model is built.
    monkeypatch.setattr(PolicySpec, "trunk", lambda self: pytest.fail(f"built {self.backbone}'s trunk to prepare"))
    PolicySpec("vgg16", "random", features, 0, None, None).prepare(64)
    assert _file(tmp_path) == kept


def test_libraries_unused_for_a_month_are_removed_when_another_is_built_and_a_load_counts_as_use(tmp_path):
    day = 86400
    ages = {"old": trunk_cache.UNUSED_DAYS + 1, "recent": trunk_cache.UNUSED_DAYS - 1}
    for name, age in ages.items():
        (tmp_path / f"{name}.so").write_bytes(b"a library of another trunk")
        os.utime(tmp_path / f"{name}.so", (time.time() - age * day,) * 2)
    (tmp_path / "notes.txt").write_text("not a library")
    os.utime(tmp_path / "notes.txt", (time.time() - 99 * day,) * 2)
    trunk = _trunk("fp32", name="pixels")  # the quickest to build
    example = trunk.preprocess(_images(2))
    built = trunk.library(example, tmp_path).path
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([built.name, "recent.so", "notes.txt"])
    # Loaded a month and more after it was built, the library counts as used again and is kept.
    os.utime(built, (time.time() - 40 * day,) * 2)
    assert _trunk("fp32", name="pixels").library(example, tmp_path).path == built
    assert time.time() - built.stat().st_mtime < day
    assert trunk_cache.prune(tmp_path, keep=tmp_path / "none.so") == []  # nothing left that old


def test_a_library_is_kept_per_trunk_its_code_cpu_input_threads_build_and_environment(monkeypatch, tmp_path):
    trunk = Trunk(NAME, "random", "stride16", "fp32", 0, compile=True, batch=2)
    identity = trunk.identity()
    assert identity == {"name": NAME, "layer": "stride16", "precision": "fp32", "fingerprint": trunk.fingerprint,
                        "code": backbones.SOURCE_SHA256, "torchvision": importlib.metadata.version("torchvision"),
                        "cpu": identity["cpu"], "flags": identity["flags"]}
    # The trunk's code is backbones.py's (the weights' fingerprint misses modules without weights); its
    # comments and docstrings are not.
    source = Path(backbones.__file__).read_text()
    assert backbones.SOURCE_SHA256 == trunk_cache.source_sha256(backbones.__file__)
    docstring = '"""' + "The seven pretrained CNN backbones"
    assert source.count(docstring) == 1
    edited = {"comment": source + "\n# a comment\n", "docstring": source.replace(docstring, docstring + " (edited)"),
              "code": source + "\nPIXEL_BLOCK = 2\n", "a string statement": source + '\n"""not a docstring"""\n'}
    for change, text in edited.items():
        path = tmp_path / f"{change}.py"
        path.write_text(text)
        assert (trunk_cache.source_sha256(path) == backbones.SOURCE_SHA256) == (change in ("comment", "docstring")), \
            change
    monkeypatch.setattr("pickbench.core.machine.cpu", lambda: ("another CPU", {"avx2"}))
    assert (trunk.identity()["cpu"], trunk.identity()["flags"]) == ("another CPU", ["avx2"])
    monkeypatch.undo()
    x = torch.zeros(2, 3, 64, 64).contiguous(memory_format=torch.channels_last)
    key = trunk_cache.library_key(identity, tuple(x.shape), x.stride(), 1)
    assert key == trunk_cache.library_key(dict(identity), tuple(x.shape), x.stride(), 1)
    others = [trunk_cache.library_key({**identity, field: "other"}, tuple(x.shape), x.stride(), 1)
              for field in identity]
    others += [trunk_cache.library_key(identity, (4, 3, 64, 64), x.stride(), 1),
               trunk_cache.library_key(identity, tuple(x.shape), x.contiguous().stride(), 1),
               trunk_cache.library_key(identity, tuple(x.shape), x.stride(), 2)]
    for module, field in ((torch, "__version__"), (trunk_cache, "SOURCE_SHA256"), (trunk_cache, "compiler")):
        with monkeypatch.context() as patch:
            patch.setattr(module, field, (lambda: "other") if field == "compiler" else "other")
            others.append(trunk_cache.library_key(identity, tuple(x.shape), x.stride(), 1))
    for variable in ("TORCHINDUCTOR_MAX_AUTOTUNE", "ATEN_CPU_CAPABILITY", "ONEDNN_MAX_CPU_ISA"):
        with monkeypatch.context() as patch:
            patch.setenv(variable, "other")
            others.append(trunk_cache.library_key(identity, tuple(x.shape), x.stride(), 1))
    assert len({key, *others}) == len(others) + 1
    # Logging and inductor's own cache folder change no bit, so they keep the library.
    for variable in ("ONEDNN_VERBOSE", "TORCHINDUCTOR_CACHE_DIR", "PICKBENCH_UNRELATED"):
        with monkeypatch.context() as patch:
            patch.setenv(variable, "1")
            assert trunk_cache.library_key(identity, tuple(x.shape), x.stride(), 1) == key, variable
    name, version = trunk_cache.compiler().split(": ", 1)
    assert name and version  # the compiler inductor found, with its version


def test_the_cache_folder_is_the_environment_s_or_the_user_s(monkeypatch, tmp_path):
    monkeypatch.setenv(trunk_cache.CACHE_ENV, str(tmp_path))
    assert trunk_cache.cache_dir() == tmp_path
    monkeypatch.delenv(trunk_cache.CACHE_ENV)
    assert trunk_cache.cache_dir().parts[-3:] == (".cache", "pickbench", "trunks")
