"""Outputs on disk, written atomically: a temporary path in the same folder, renamed when complete.

Arrays live in a few shards per folder (DVC is slow with many small files), listed in manifest.json with
their sample counts and sha256, which the next stage checks before it trusts a shard.
"""
from __future__ import annotations

import contextlib
import glob
import hashlib
import json
import os
import resource
import shutil
import stat
import tempfile
from pathlib import Path

import numpy as np

from pickbench.core.errors import DataError

MANIFEST = "manifest.json"


def remove_stale_temporaries(path: Path) -> None:
    """Remove the temporaries an earlier writer of `path` left when it was killed (SIGKILL skips its cleanup):
    otherwise they pile up, and in a folder another stage depends on they would change its hash."""
    for stale in path.parent.glob(f".{glob.escape(path.name)}.tmp-*"):
        if stale.is_dir():
            shutil.rmtree(stale, ignore_errors=True)
        else:
            stale.unlink(missing_ok=True)


@contextlib.contextmanager
def atomic_dir(path: str | Path):
    """Yield a temporary folder beside `path`; when the block ends without error it replaces `path`."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(path)
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.tmp-", dir=path.parent))
    os.chmod(tmp, 0o755)
    try:
        yield tmp
        if path.exists():
            shutil.rmtree(path) if path.is_dir() else path.unlink()
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.tmp-", dir=path.parent)
    os.chmod(tmp, 0o644)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def user_temp_folder(name: str) -> Path:
    """`<system temporary folder>/<name>-<uid>`, mode 0700: a cache shared by every process of this user and by
    no other user (whose files could not be trusted, nor this user's written into theirs)."""
    return _own_folder(Path(tempfile.gettempdir()) / f"{name}-{os.getuid()}")


def _own_folder(folder: Path) -> Path:
    """`folder`, made where missing, once checked to be a folder of this user's alone."""
    folder.mkdir(mode=0o700, exist_ok=True)
    found = os.lstat(folder)  # the entry itself: a link planted in a shared folder is not followed
    if not stat.S_ISDIR(found.st_mode) or found.st_uid != os.getuid() or found.st_mode & 0o077:
        raise DataError(f"{folder} is not a folder of this user's alone (a link, another user's, or open to "
                        f"others: mode {stat.filemode(found.st_mode)}); remove it, or set TMPDIR to a folder "
                        f"of your own")
    return folder


def write_shared_file(path: str | Path, data: bytes) -> None:
    """Write `path` where it is missing, for a cache file that processes may write at the same time, with the
    same bytes (named by its content or its maker): whole under a temporary of this call's own, renamed onto
    its name, so that no process reads half a file. Unlike atomic_write_bytes it leaves other writers'
    temporaries alone: they may be writing still."""
    path = Path(path)
    if path.exists():
        return
    # A cleaner of old temporary files may have taken the folder since user_temp_folder checked it, and another
    # user may have made one of that name since: checked again.
    _own_folder(path.parent)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    finally:
        Path(tmp).unlink(missing_ok=True)


def write_json(path: str | Path, data) -> None:
    atomic_write_bytes(path, (json.dumps(data, indent=2, sort_keys=True) + "\n").encode())


def peak_rss_mib() -> float:
    """The largest resident memory of this process or of any child it has waited for (its pool workers), MiB."""
    kib = max(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)
    return round(kib / 1024, 1)  # Linux reports ru_maxrss in KiB


def write_metrics(path: str | Path, metrics: dict) -> None:
    """A stage's metrics, with the peak memory it took: a measurement of the machine, like its seconds."""
    write_json(path, {**metrics, "peak_rss_mib": peak_rss_mib()})


def read_json(path: str | Path, what: str = "file"):
    path = Path(path)
    if not path.exists():
        raise DataError(f"{path} is missing ({what}); run the stage that writes it (dvc repro)")
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as error:
        raise DataError(f"{path} is not valid JSON ({error}); rerun the stage that writes it") from None


def file_sha256(path: Path) -> str:
    """The file's SHA-256, hex: what manifests and checkpoints record to recognise a file."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 22), b""):
            h.update(block)
    return h.hexdigest()


def write_npz(path, arrays: dict[str, np.ndarray]) -> None:
    """An .npz that np.load reads, byte for byte the same for the same arrays: np.savez stamps every entry
    with the current time, so equal data gave different files (and different DVC hashes)."""
    import zipfile

    with zipfile.ZipFile(path, "w", zipfile.ZIP_STORED, allowZip64=True) as archive:
        for key, array in arrays.items():
            info = zipfile.ZipInfo(f"{key}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            with archive.open(info, "w", force_zip64=True) as entry:
                np.lib.format.write_array(entry, np.asanyarray(array), allow_pickle=False)


def save_arrays(path: str | Path, arrays: dict[str, np.ndarray]) -> None:
    """A few arrays in one .npz (write_npz's bytes), written atomically."""
    import io

    buffer = io.BytesIO()
    write_npz(buffer, arrays)
    atomic_write_bytes(path, buffer.getvalue())


def load_arrays(path: str | Path) -> dict[str, np.ndarray]:
    """The arrays save_arrays wrote; a missing or damaged file says which stage to rerun."""
    path = Path(path)
    if not path.exists():
        raise DataError(f"{path} is missing; run the stage that writes it (dvc repro)")
    import zipfile

    try:
        with np.load(path, allow_pickle=False) as data:
            return {k: data[k] for k in data.files}
    except (ValueError, OSError, EOFError, zipfile.BadZipFile) as error:
        raise DataError(f"{path} is truncated or corrupt ({error}); rerun the stage that writes it") from None


class ShardWriter:
    """Writes arrays of equal length as numbered .npz shards into a folder, then the manifest."""

    def __init__(self, folder: Path, meta: dict | None = None):
        self.folder = Path(folder)
        self.meta = dict(meta or {})
        self.shards: list[dict] = []

    def write(self, arrays: dict[str, np.ndarray]) -> None:
        lengths = {len(a) for a in arrays.values()}
        if len(lengths) != 1:
            raise ValueError(f"shard arrays differ in length: { {k: len(v) for k, v in arrays.items()} }")
        name = f"shard-{len(self.shards):04d}.npz"
        path = self.folder / name
        write_npz(path, arrays)
        self.shards.append({"file": name, "samples": lengths.pop(), "sha256": file_sha256(path)})

    def close(self) -> dict:
        manifest = {**self.meta, "shards": self.shards, "samples": sum(s["samples"] for s in self.shards)}
        write_json(self.folder / MANIFEST, manifest)
        return manifest


def read_manifest(folder: str | Path) -> dict:
    folder = Path(folder)
    manifest = read_json(folder / MANIFEST, "the shard manifest")
    if "shards" not in manifest:
        raise DataError(f"{folder / MANIFEST} lists no shards; rerun the stage that writes {folder}")
    return manifest


def read_shard(folder: str | Path, entry: dict, keys: list[str] | None = None) -> dict[str, np.ndarray]:
    """One shard's arrays, after checking its checksum and length against the manifest."""
    path = Path(folder) / entry["file"]
    if not path.exists():
        raise DataError(f"{path} is missing; rerun the stage that writes {folder}")
    if file_sha256(path) != entry["sha256"]:
        raise DataError(f"{path} is truncated or corrupt (checksum differs from {MANIFEST}); "
                        f"rerun the stage that writes {folder}")
    with np.load(path) as data:
        missing = sorted(set(keys or ()) - set(data.files))
        if missing:
            raise DataError(f"{path} has no {', '.join(missing)} (written by an older version?); rerun the stage "
                            f"that writes {folder}")
        out = {k: data[k] for k in (keys or data.files)}
    for k, a in out.items():
        if len(a) != entry["samples"]:
            raise DataError(f"{path}: {k} has {len(a)} samples, the manifest says {entry['samples']}")
    return out


def read_all(folder: str | Path, keys: list[str] | None = None) -> dict[str, np.ndarray]:
    """All shards of a folder, concatenated per key, in order."""
    manifest = read_manifest(folder)
    parts = [read_shard(folder, entry, keys) for entry in manifest["shards"]]
    if not parts:
        raise DataError(f"{folder} holds no samples; check the stage's params")
    return {k: np.concatenate([part[k] for part in parts]) for k in parts[0]}


def save_torch(path: str | Path, obj) -> None:
    """A checkpoint of tensors and plain values, written atomically."""
    import io

    import torch

    buffer = io.BytesIO()
    torch.save(obj, buffer)
    atomic_write_bytes(path, buffer.getvalue())


def load_torch(path: str | Path):
    """A checkpoint, loaded with weights_only=True (no code runs from the file)."""
    import torch

    path = Path(path)
    if not path.exists():
        raise DataError(f"{path} is missing; run the train stage that writes it (dvc repro)")
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as error:
        raise DataError(f"{path} does not load as a safe checkpoint (weights_only=True): {error}; "
                        f"rerun the train stage that writes it") from None


def save_seed_checkpoints(folder: str | Path, checkpoints: dict[int, dict]) -> None:
    """A pair's trained heads, one checkpoint per training seed (seed<s>.pt), written as one folder atomically:
    a seed's file holds only that seed's training, so adding a seed leaves the others' bytes as they were."""
    with atomic_dir(folder) as tmp:
        for seed, checkpoint in checkpoints.items():
            save_torch(tmp / f"seed{seed}.pt", checkpoint)


def load_seed_checkpoints(folder: str | Path) -> dict[int, dict]:
    """{training seed: checkpoint} of a pair's models folder, in ascending seed order."""
    folder = Path(folder)
    files = {int(f.stem[4:]): f for f in folder.glob("seed*.pt")} if folder.is_dir() else {}
    if not files:
        raise DataError(f"{folder} holds no trained heads (seed<s>.pt); run the train stage that writes it "
                        f"(dvc repro)")
    return {seed: load_torch(files[seed]) for seed in sorted(files)}


def write_csv(path: str | Path, rows: list[dict]) -> None:
    import pandas as pd

    atomic_write_bytes(path, pd.DataFrame(rows).to_csv(index=False, lineterminator="\n").encode())
