"""The seven pretrained CNN backbones and the `pixels` control: registry, weights, preprocessing and batched
trunk extraction.

Weights come through torchvision's weights API, which reads TORCH_HOME's cache (hub/checkpoints/) and downloads
where there is network. `auto` takes ImageNet weights where the cache has the file, else a seeded random init:
nothing here can download, and every result says which weights it used.
"""
from __future__ import annotations

import hashlib
import importlib.metadata
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from pickbench.core import machine, seeding
from pickbench.core.errors import ParamsError
from pickbench.core.schema import BACKBONES
from pickbench.vision import trunk_cache

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)
STRIDES = {"final": 32, "stride16": 16}
PIXEL_BLOCK = 4  # the pixels control stacks 4 x 4 blocks of its downsampled image along channels
# This file's code: a compiled library is valid only for the trunk code it was built from (the cuts below, the
# pixels control, modules without weights, which the weights' fingerprint does not see).
SOURCE_SHA256 = trunk_cache.source_sha256(__file__)


def _resnet(model, layer):
    parts = [model.conv1, model.bn1, model.relu, model.maxpool, model.layer1, model.layer2, model.layer3]
    return parts + ([model.layer4] if layer == "final" else [])


def _vgg(model, layer):
    return list(model.features) if layer == "final" else list(model.features)[:-1]


def _mobilenet(model, layer):
    return list(model.features) if layer == "final" else list(model.features)[:14]


def _densenet(model, layer):
    return list(model.features) + [nn.ReLU()] if layer == "final" else list(model.features)[:9]


def _mnasnet(model, layer):
    return list(model.layers) if layer == "final" else list(model.layers)[:12]


class PixelGrid(nn.Module):
    """The `pixels` control, no CNN: the image itself on the grid a CNN's map of `stride` would have. The image
    is area-averaged to 4 x that grid and each 4 x 4 block is stacked along channels (space to depth), so that
    at stride 16 the heads see a 56 x 56 image as a 14 x 14 map of 48 channels."""

    def __init__(self, stride: int):
        super().__init__()
        self.pool = stride // PIXEL_BLOCK

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.pixel_unshuffle(F.avg_pool2d(x, self.pool), PIXEL_BLOCK)


def _pixels(model, layer):
    return [PixelGrid(STRIDES[layer])]


@dataclass(frozen=True)
class Spec:
    parts: object  # (model, layer) -> the trunk's modules, in order
    channels: dict  # layer -> channels of that map
    torchvision: bool = True  # a torchvision model with ImageNet weights (not the pixels control)


# Adding a backbone: one entry here (torchvision's name) and one block under `backbones:` in conf/backbones.yaml.
REGISTRY: dict[str, Spec] = {
    "resnet50": Spec(_resnet, {"final": 2048, "stride16": 1024}),
    "resnext50_32x4d": Spec(_resnet, {"final": 2048, "stride16": 1024}),
    "vgg16": Spec(_vgg, {"final": 512, "stride16": 512}),
    "vgg19": Spec(_vgg, {"final": 512, "stride16": 512}),
    "mobilenet_v2": Spec(_mobilenet, {"final": 1280, "stride16": 96}),
    "densenet121": Spec(_densenet, {"final": 1024, "stride16": 1024}),
    "mnasnet1_0": Spec(_mnasnet, {"final": 1280, "stride16": 96}),
    "pixels": Spec(_pixels, {"final": 3 * PIXEL_BLOCK ** 2, "stride16": 3 * PIXEL_BLOCK ** 2}, torchvision=False),
}
assert tuple(sorted(REGISTRY)) == tuple(sorted(BACKBONES)), "schema.BACKBONES and REGISTRY must list the same names"


# Images per trunk pass by precision: bf16 (AMX) was fastest at 32; fp32 on an AVX2 EPYC (1 MB of L2 a core)
# ran faster the smaller the batch, 2 fastest (timings in docs/speed.md).
TRUNK_BATCH = {"bf16": 32, "fp32": 2}
# Trunks that run fp32 fastest as plain eager passes of one image: the VGGs' 3x3 convolutions are oneDNN's own
# best case, and inductor's freezing only added overhead: they run at the fp32 matmul peak (docs/speed.md).
EAGER_IN_FP32 = {"vgg16", "vgg19"}
GPU_TRUNK_BATCH = 64


def trunk_recipe(name: str, precision: str, trunk_batch: int, compile: bool,
                 device: str = "cpu") -> tuple[int, bool]:
    """How a trunk runs on this machine's resolved device: (images a pass, compiled). features.trunk_batch is
    taken as given, 0 is the device's choice for the resolved precision; the VGGs in fp32 on a CPU run eager, one
    image a pass, whatever features.compile says. On a GPU a trunk runs eager (the compiled libraries are CPU
    code), GPU_TRUNK_BATCH images a pass."""
    if device == "cuda":
        return trunk_batch or GPU_TRUNK_BATCH, False
    resolved = machine.resolve_precision(precision)
    eager_fp32 = resolved == "fp32" and name in EAGER_IN_FP32
    batch = trunk_batch or (1 if eager_fp32 else TRUNK_BATCH[resolved])
    return batch, compile and not eager_fp32


def features_trunk(name: str, weights: str, features, seed: int, batch: int | None = None,
                   trunk_seed: int = 0) -> "Trunk":
    """The trunk params.yaml's `features` section describes, at its trunk batch unless `batch` is given."""
    device = machine.resolve_device(features.device)
    recipe_batch, compiled = trunk_recipe(name, features.precision, features.trunk_batch, features.compile, device)
    return Trunk(name, weights, features.layer, features.precision, seed, compiled, batch or recipe_batch,
                 trunk_seed=trunk_seed, device=device)


def params_trunk(name: str, params, batch: int | None = None, features=None) -> "Trunk":
    """The trunk the loaded params (seed, features, backbones) describe for backbone `name`: its weights and
    random draw (backbones.<name>), at the features section's recipe, or that of `features` (another precision)."""
    backbone = params.backbones[name]
    return features_trunk(name, backbone.weights, features or params.features, params.seed, batch,
                          trunk_seed=backbone.trunk_seed)


def cached_weights_file(name: str) -> Path:
    """Where torchvision keeps the ImageNet file of a backbone (under TORCH_HOME)."""
    from torchvision.models import get_model_weights

    url = get_model_weights(name).DEFAULT.url
    return Path(torch.hub.get_dir()) / "checkpoints" / Path(url).name


def build(name: str, weights: str, seed: int, trunk_seed: int = 0) -> tuple[nn.Module, str]:
    """The whole torchvision model and the weights it got ('imagenet' or 'random', the random ones draw number
    `trunk_seed` of (seed, name); 'none' for the pixels control, which has no model)."""
    from torchvision.models import get_model, get_model_weights

    if name not in REGISTRY:
        raise ParamsError(f"unknown backbone {name!r}; valid backbones: {', '.join(REGISTRY)}")
    if weights not in ("auto", "imagenet", "random"):
        raise ParamsError(f"backbones.{name}.weights: {weights!r}; valid: auto, imagenet, random")
    if not REGISTRY[name].torchvision:
        if weights != "auto":
            raise ParamsError(f"backbones.{name}.weights: {weights!r}; the {name} control has no weights, so "
                              f"the only valid value is auto")
        if trunk_seed:
            raise ParamsError(f"backbones.{name}.trunk_seed: {trunk_seed}; the {name} control has no weights to "
                              f"draw, so the only valid value is 0")
        return nn.Identity(), "none"
    use_imagenet = weights == "imagenet" or (weights == "auto" and cached_weights_file(name).exists())
    if use_imagenet:
        if trunk_seed:
            raise ParamsError(f"backbones.{name}.trunk_seed: {trunk_seed} draws other random weights, but this trunk "
                              f"has ImageNet weights (weights {weights!r}): use weights 'random', or trunk_seed 0")
        try:
            return get_model(name, weights=get_model_weights(name).DEFAULT), "imagenet"
        except Exception as error:  # no network and no cached file, or a corrupt file
            raise ParamsError(
                f"backbones.{name}.weights is 'imagenet' but the ImageNet weights could not be loaded ({error}). "
                f"Put the file at {cached_weights_file(name)} (TORCH_HOME), or use weights 'auto' or 'random'.") from None
    with seeding.torch_init(seeding.torch_seed(seed, "backbone", name, trunk_seed)):
        return get_model(name, weights=None), "random"


def fingerprint(module: nn.Module) -> str:
    """A short hash of a module's weights: the evaluate stage checks it is running the trunk features used."""
    h = hashlib.sha256()
    for key, value in module.state_dict().items():
        h.update(key.encode())
        h.update(value.detach().to(torch.float32).contiguous().numpy().tobytes())
    return h.hexdigest()[:16]


class Trunk:
    """A frozen convolutional trunk: uint8 RGB images in, float32 feature maps out (in the CPU's memory), `batch`
    images a pass (the one shape a compiled trunk is compiled for), on `device` (resolved: cpu or cuda)."""

    def __init__(self, name: str, weights: str, layer: str, precision: str, seed: int, compile: bool = False,
                 batch: int = 32, on_disk: bool = True, trunk_seed: int = 0, device: str = "cpu"):
        model, self.weights_used = build(name, weights, seed, trunk_seed)
        self.name, self.layer, self.batch = name, layer, batch
        self.module = nn.Sequential(*REGISTRY[name].parts(model, layer)).eval()
        for parameter in self.module.parameters():
            parameter.requires_grad_(False)
        self.fingerprint = fingerprint(self.module)
        # The pixels control's pooling runs in float32 whatever autocast says: label it so.
        self.device = device
        self.precision = machine.resolve_precision(precision, device) if REGISTRY[name].torchvision else "fp32"
        # bf16 as autocast over fp32 weights, compiled with the weights frozen (folded and pre-packed in bf16):
        # on the AMX machine 1.4x the same compiled on bf16 weights for resnet50 (make bench's anchors).
        self.module = self.module.to(device, memory_format=torch.channels_last)
        # Compiled, a trunk runs one input shape (batches are padded to it): as a library kept on disk
        # (trunk_cache: built once, then loaded by every process in milliseconds, the same maps bit for bit), or
        # with on_disk=False through torch.compile, which compiles again in every process (inductor's on-disk
        # cache cannot keep a graph with frozen weights: docs/speed.md, "Compiling the trunks"); make bench and the tests
        # hold the library against it.
        self.compiled, self.on_disk = compile, on_disk
        self._libraries: dict[tuple, trunk_cache.Library] = {}  # (input shape, strides, threads, folder) -> it
        if self.compiled and not on_disk:
            import torch._inductor.config as inductor

            inductor.freezing = True
            self._torch_compiled = torch.compile(self.module)
        self.channels = REGISTRY[name].channels[layer]
        self._mean = torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1)
        self._std = torch.tensor(IMAGENET_STD).view(1, 3, 1, 1)

    def identity(self) -> dict:
        """What a compiled library of this trunk is valid for besides its input: the backbone, layer, precision,
        weights' fingerprint, the code that made the module (this file, torchvision's version), and this CPU's
        model and flags (a library holds kernels for its instruction set)."""
        model, flags = machine.cpu()
        return {"name": self.name, "layer": self.layer, "precision": self.precision,
                "fingerprint": self.fingerprint, "code": SOURCE_SHA256,
                "torchvision": importlib.metadata.version("torchvision"), "cpu": model, "flags": sorted(flags)}

    def library(self, x: torch.Tensor, folder: Path | None = None) -> "trunk_cache.Library":
        """The compiled library for inputs like `x` at this process's thread count, loaded (or built) from
        `folder` (default trunk_cache.cache_dir()) at its first use and kept in this trunk."""
        key = (tuple(x.shape), x.stride(), torch.get_num_threads(), folder)
        if key not in self._libraries:
            self._libraries[key], _ = trunk_cache.load_or_build(self.module, self.identity(), x, folder)
        return self._libraries[key]

    def _run(self, x: torch.Tensor) -> torch.Tensor:
        if self.compiled and self.on_disk:
            return self.library(x)(x)  # built under autocast where bf16
        with torch.autocast(self.device, dtype=torch.bfloat16, enabled=self.precision == "bf16"):
            return (self._torch_compiled if self.compiled else self.module)(x)

    def preprocess(self, images: np.ndarray) -> torch.Tensor:
        x = torch.from_numpy(np.ascontiguousarray(images)).permute(0, 3, 1, 2).float().div_(255.0)
        x = (x - self._mean) / self._std
        return x.contiguous(memory_format=torch.channels_last).to(self.device)

    @torch.inference_mode()
    def __call__(self, images: np.ndarray, batch_size: int | None = None) -> torch.Tensor:
        """(n, H, W, 3) uint8 -> (n, C, h, w) float32, batch_size (default: the trunk's batch) images a pass."""
        if len(images) == 0:
            raise ValueError("Trunk: no images to encode")
        batch_size = batch_size or self.batch
        out = None
        for start in range(0, len(images), batch_size):
            x = self.preprocess(images[start:start + batch_size])
            n = len(x)
            if self.compiled and n < batch_size:
                x = torch.cat([x, x[-1:].expand(batch_size - n, *x.shape[1:])]).contiguous(
                    memory_format=torch.channels_last)
            maps = self._run(x)[:n]
            if out is None:
                out = torch.empty((len(images), *maps.shape[1:]), dtype=torch.float32)
            # One copy, to float32 and the contiguous layout at once, into the output: converting, then making
            # contiguous, then concatenating the passes cost the 1,024-channel trunks about 5 % (same values).
            out[start:start + n] = maps
        return out
