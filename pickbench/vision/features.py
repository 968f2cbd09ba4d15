"""Feature maps of image pairs through a frozen trunk, cached as float16 shards aligned with the demo shards.

Every sample is a pair of images: guide_pick's stereo pair (left, right), cobot_grasp's RGB and depth (the
depth on three channels). Both go through the same frozen trunk (paper 2's two trunks are the same
pretrained network, so one set of weights serves both) and the two maps are concatenated along channels, as
both papers do. Random-init activations span about 1e-9 to 1e2 across trunks, so every channel of each slot
is standardised by its mean and spread over the first demo images before float16 (or it underflows; and
uncentred random ResNet50 maps left the guiding head stuck on the majority motion: 56 % against 89 %
centred). The statistics are stored beside the shards and applied again in closed loop.
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import torch

from pickbench.core import store
from pickbench.core.errors import DataError, ParamsError
from pickbench.core.progress import Progress
from pickbench.vision.backbones import Trunk

STATS = "channel_stats.npy"


def channel_stats(maps: torch.Tensor) -> np.ndarray:
    """(2, C): each channel's mean over (images, height, width), and 1 / its spread (1 for dead channels)."""
    flat = maps.transpose(0, 1).reshape(maps.shape[1], -1).double()
    mean, spread = flat.mean(dim=1).numpy(), flat.std(dim=1).numpy()
    scale = np.where(spread > 1e-30, 1.0 / np.maximum(spread, 1e-30), 1.0)
    return np.stack([mean, scale]).astype(np.float32)


def pair_stats(trunk: Trunk, pairs: np.ndarray) -> np.ndarray:
    """(2, 2C): channel_stats of the first slot's maps, then of the second's."""
    return np.concatenate([channel_stats(trunk(pairs[:, slot])) for slot in (0, 1)], axis=1)


class PairEncoder:
    """Image pairs (n, 2, H, W, 3) uint8 -> (n, 2C, h, w): the trunk's standardised maps, first slot then second.
    batch_size: the pairs its callers hand it at a time (the trunk runs its own batch within them)."""

    def __init__(self, trunk: Trunk, stats: np.ndarray, batch_size: int):
        self.trunk, self.batch_size = trunk, batch_size
        stats = torch.from_numpy(np.asarray(stats, np.float32))
        self.mean, self.scale = stats[0].view(1, -1, 1, 1), stats[1].view(1, -1, 1, 1)

    def half(self, pairs: np.ndarray) -> torch.Tensor:
        """The standardised maps in float16, as the features stage stores them."""
        n = len(pairs)
        maps = self.trunk(pairs.reshape(2 * n, *pairs.shape[2:]))
        maps = maps.reshape(n, 2 * maps.shape[1], *maps.shape[2:])
        with torch.inference_mode():  # the trunk's maps are inference tensors: updated in place only in here
            return maps.sub_(self.mean).mul_(self.scale).to(torch.float16)

    def __call__(self, pairs: np.ndarray) -> torch.Tensor:
        """float32 maps rounded through float16, the precision the features stage stores, so that in closed loop
        the heads see the values they were trained on (the stored features are unchanged by it). Up to the
        trunk's batch: the features stage runs trunk_batch images a pass, the closed loop one stereo pair, and
        kernels for another batch can differ in the last bits, which the float16 rounding hides in most
        values but not in all."""
        return self.half(pairs).float()


def encode_half(encoder: PairEncoder, pairs: np.ndarray, batch_size: int) -> torch.Tensor:
    """encoder(pairs) as float16, encoded batch_size pairs at a time so that only one chunk is ever float32 (a
    whole shard of 2048-channel maps is 1.6 GB in float32). Each chunk is 2 x batch_size images, whole trunk
    batches (extract checks), so the trunk runs the same batches as on the whole shard and the result is the
    same."""
    half = None
    for start in range(0, len(pairs), batch_size):
        chunk = encoder.half(pairs[start:start + batch_size])
        if half is None:
            half = torch.empty((len(pairs), *chunk.shape[1:]), dtype=torch.float16)
        half[start:start + len(chunk)] = chunk
    return half


def extract(demos_dir, out_dir, trunk: Trunk, batch_size: int, scale_images: int, meta: dict) -> dict:
    """Features of every image pair of a demo folder into out_dir (atomically); returns the stage's metrics."""
    if (2 * batch_size) % trunk.batch:
        raise ParamsError(f"features.trunk_batch {trunk.batch} must divide 2 x features.batch_size ({2 * batch_size} "
                          f"images a chunk), so that every chunk is whole trunk passes")
    start = time.perf_counter()
    manifest = store.read_manifest(demos_dir)
    total = manifest["samples"]
    images = 0
    compute = 0.0
    encoder = None
    with store.atomic_dir(out_dir) as tmp, Progress(total=total, desc=f"features {trunk.name}", unit="pair") as bar:
        writer = store.ShardWriter(tmp, {**meta, "demos_samples": total,
                                         "demos_shards": [entry["sha256"] for entry in manifest["shards"]]})
        for entry in manifest["shards"]:
            pairs = store.read_shard(demos_dir, entry, ["images"])["images"]
            if encoder is None:
                # The statistics pass also compiles the trunk (one input shape: Trunk pads its last batch), so
                # the rate below is the steady extraction rate, as make bench times it.
                stats = pair_stats(trunk, pairs[: max(1, (scale_images + 1) // 2)])
                np.save(tmp / STATS, stats)
                # into the manifest, and so into every checkpoint trained on these features (load_stats)
                writer.meta["stats_sha256"] = store.file_sha256(tmp / STATS)
                encoder = PairEncoder(trunk, stats, batch_size)
            t0 = time.perf_counter()
            half = encode_half(encoder, pairs, batch_size)
            compute += time.perf_counter() - t0
            images += 2 * len(pairs)
            # inf and NaN are the float16 values whose exponent bits are all set: an integer test, several
            # times faster than torch.isfinite on float16 here
            if ((half.view(torch.int16) & 0x7C00) == 0x7C00).any():
                raise DataError(f"{trunk.name}: features overflow float16 after scaling; raise "
                                f"features.scale_images (now {scale_images}) for steadier channel statistics")
            writer.write({"features": half.numpy()})
            bar.update(len(pairs))
        out = writer.close()
    shape = [int(s) for s in half.shape[1:]]
    return {
        "weights": trunk.weights_used,
        "device": trunk.device,
        "precision": trunk.precision,
        "compiled": trunk.compiled,
        "trunk_batch": trunk.batch,
        "layer": trunk.layer,
        "fingerprint": trunk.fingerprint,
        "feature_shape": shape,
        "dtype": "float16",
        "samples": out["samples"],
        "images_per_second": images / compute,
        "seconds": time.perf_counter() - start,
    }


def load_stats(features_dir, channels: int, sha256: str | None = None) -> np.ndarray:
    """The (2, 2 * channels) statistics a features stage stored for a trunk of `channels` channels; with sha256
    (a checkpoint's stats_sha256), checked to be the ones the model was trained with."""
    path = Path(features_dir) / STATS
    if not path.exists():
        raise DataError(f"{path} is missing; rerun the features stage")
    try:
        stats = np.load(path)
    except (ValueError, EOFError, OSError) as error:  # truncated, empty, not an .npy file
        raise DataError(f"{path} is corrupt ({error or type(error).__name__}); rerun the features stage") from None
    if stats.shape != (2, 2 * channels) or not np.isfinite(stats).all():
        raise DataError(f"{path} holds {stats.shape} values, the trunk has 2 x {channels} channels (or they are "
                        f"not finite); rerun the features stage")
    if sha256 is not None and store.file_sha256(path) != sha256:
        raise DataError(f"{path} is not the statistics the model was trained with (its checksum differs from the "
                        f"checkpoint's stats_sha256); rerun the features stage, then train")
    return stats
