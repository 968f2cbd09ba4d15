"""Stereo feature maps through a frozen trunk, cached as float16 shards aligned with the demo shards.

The left and right maps are concatenated along channels, as the paper does. Random-init activations span
about 1e-9 to 1e2 across trunks, so every channel is scaled by its spread over the first demo images before
float16 (or it underflows); the scale is stored beside the shards and applied again in closed loop.
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from pickbench import store
from pickbench.backbones import Trunk

SCALE = "scale.npy"


def channel_scale(maps: torch.Tensor) -> np.ndarray:
    """1 / the spread of each channel over (images, height, width); dead channels keep scale 1."""
    spread = maps.transpose(0, 1).reshape(maps.shape[1], -1).std(dim=1).double().numpy()
    return np.where(spread > 1e-30, 1.0 / np.maximum(spread, 1e-30), 1.0).astype(np.float32)


class StereoEncoder:
    """A stereo pair (n, 2, H, W, 3) uint8 -> (n, 2C, h, w): the trunk's scaled left then right maps."""

    def __init__(self, trunk: Trunk, scale: np.ndarray, batch_size: int):
        self.trunk, self.batch_size = trunk, batch_size
        self.scale = torch.from_numpy(np.asarray(scale, np.float32)).view(1, -1, 1, 1)

    def __call__(self, pairs: np.ndarray) -> torch.Tensor:
        n = len(pairs)
        maps = self.trunk(pairs.reshape(2 * n, *pairs.shape[2:]), self.batch_size) * self.scale
        return maps.reshape(n, 2 * maps.shape[1], *maps.shape[2:])


def extract(demos_dir, out_dir, trunk: Trunk, batch_size: int, scale_images: int, meta: dict) -> dict:
    """Features of every stereo pair of a demo folder into out_dir (atomically); returns the stage's metrics."""
    start = time.perf_counter()
    manifest = store.read_manifest(demos_dir)
    total = manifest["samples"]
    images = 0
    compute = 0.0
    encoder = None
    with store.atomic_dir(out_dir) as tmp, tqdm(total=total, desc=f"features {trunk.name}", unit="pair") as bar:
        writer = store.ShardWriter(tmp, {**meta, "demos_samples": total,
                                         "demos_shards": [entry["sha256"] for entry in manifest["shards"]]})
        for entry in manifest["shards"]:
            pairs = store.read_shard(demos_dir, entry, ["images"])["images"]
            t0 = time.perf_counter()
            if encoder is None:
                first = pairs[: max(1, (scale_images + 1) // 2)]
                scale = channel_scale(trunk(first.reshape(-1, *first.shape[2:]), batch_size))
                np.save(tmp / SCALE, scale)
                encoder = StereoEncoder(trunk, scale, batch_size)
            maps = encoder(pairs)
            compute += time.perf_counter() - t0
            images += 2 * len(pairs)
            half = maps.to(torch.float16)
            if not torch.isfinite(half).all():
                raise store.DataError(f"{trunk.name}: features overflow float16 after scaling; raise "
                                      f"features.scale_images (now {scale_images}) for steadier channel statistics")
            writer.write({"features": half.numpy()})
            bar.update(len(pairs))
        out = writer.close()
    shape = [int(s) for s in maps.shape[1:]]
    return {
        "weights": trunk.weights_used,
        "precision": trunk.precision,
        "compiled": trunk.compiled,
        "layer": trunk.layer,
        "fingerprint": trunk.fingerprint,
        "feature_shape": shape,
        "dtype": "float16",
        "samples": out["samples"],
        "images_per_second": images / compute,
        "seconds": time.perf_counter() - start,
    }


def load_scale(features_dir, channels: int) -> np.ndarray:
    path = Path(features_dir) / SCALE
    if not path.exists():
        raise store.DataError(f"{path} is missing; rerun the features stage")
    try:
        scale = np.load(path)
    except ValueError as error:
        raise store.DataError(f"{path} is corrupt ({error}); rerun the features stage") from None
    if scale.shape != (channels,) or not np.isfinite(scale).all():
        raise store.DataError(f"{path} holds {scale.shape} values, the trunk has {channels} channels (or they are "
                              f"not finite); rerun the features stage")
    return scale
