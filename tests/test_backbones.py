"""Backbones: the ImageNet path through torchvision's weights API (offline, with a planted checkpoint), and a
seeded random init that is the same in every stage."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from pickbench.core import machine
from pickbench.core.errors import ParamsError
from pickbench.vision import backbones
from pickbench.vision.backbones import Trunk


@pytest.fixture()
def torch_home(tmp_path, monkeypatch):
    monkeypatch.setenv("TORCH_HOME", str(tmp_path))
    return tmp_path


def test_auto_takes_imagenet_weights_from_torch_home(torch_home):
    from torchvision.models import mobilenet_v2

    torch.manual_seed(123)
    planted = mobilenet_v2().state_dict()
    path = backbones.cached_weights_file("mobilenet_v2")
    assert str(path).startswith(str(torch_home))
    path.parent.mkdir(parents=True)
    torch.save(planted, path)
    trunk = Trunk("mobilenet_v2", "auto", "final", "fp32", seed=0)
    assert trunk.weights_used == "imagenet"
    first_conv = trunk.module[0][0].weight
    assert torch.equal(first_conv, planted["features.0.0.weight"])
    with pytest.raises(ParamsError, match="trunk_seed: 1 draws other random weights, but this trunk has ImageNet"):
        Trunk("mobilenet_v2", "auto", "final", "fp32", seed=0, trunk_seed=1)


def test_auto_without_the_file_is_a_seeded_random_init(torch_home):
    a = Trunk("mobilenet_v2", "auto", "stride16", "fp32", seed=0)
    b = Trunk("mobilenet_v2", "random", "stride16", "fp32", seed=0)
    c = Trunk("mobilenet_v2", "random", "stride16", "fp32", seed=1)
    assert a.weights_used == b.weights_used == "random"
    assert a.fingerprint == b.fingerprint != c.fingerprint


def test_a_trunk_seed_draws_other_random_weights_and_zero_is_the_committed_draw(torch_home):
    committed = Trunk("mobilenet_v2", "random", "stride16", "fp32", seed=0)
    zero = Trunk("mobilenet_v2", "random", "stride16", "fp32", seed=0, trunk_seed=0)
    others = [Trunk("mobilenet_v2", "random", "stride16", "fp32", seed=0, trunk_seed=k).fingerprint for k in (1, 2)]
    assert committed.fingerprint == zero.fingerprint and len({zero.fingerprint, *others}) == 3
    with pytest.raises(ParamsError, match="trunk_seed: 1; the pixels control has no weights to draw"):
        Trunk("pixels", "auto", "stride16", "fp32", seed=0, trunk_seed=1)


@pytest.mark.parametrize("name, layer, shape", [
    ("resnet50", "stride16", (1024, 14, 14)), ("resnet50", "final", (2048, 7, 7)),
    ("vgg16", "stride16", (512, 14, 14)), ("vgg19", "final", (512, 7, 7)),
    ("mobilenet_v2", "stride16", (96, 14, 14)), ("densenet121", "final", (1024, 7, 7)),
    ("resnext50_32x4d", "stride16", (1024, 14, 14)), ("mnasnet1_0", "stride16", (96, 14, 14)),
])
def test_every_backbone_gives_the_map_it_promises(torch_home, name, layer, shape):
    trunk = Trunk(name, "random", layer, "fp32", seed=0)
    images = np.random.default_rng(0).integers(0, 256, (2, 224, 224, 3), dtype=np.uint8)
    out = trunk(images)
    assert tuple(out.shape) == (2, *shape)
    assert trunk.channels == shape[0]
    assert torch.isfinite(out).all()


def test_the_pixels_control_is_the_downsampled_image_itself(torch_home):
    images = np.random.default_rng(2).integers(0, 256, (2, 224, 224, 3), dtype=np.uint8)
    trunk = Trunk("pixels", "auto", "stride16", "fp32", seed=0)
    assert trunk.weights_used == "none" and trunk.channels == 48
    out = trunk(images)
    assert tuple(out.shape) == (2, 48, 14, 14)
    # Channel c * 16 + 4 * i + j of cell (r, q): the mean of the 4 x 4 pixel block at (4 (4 r + i), 4 (4 q + j))
    # of colour c, standardised as every trunk's input is.
    r, q, c, i, j = 3, 5, 1, 2, 3
    top, left = 4 * (4 * r + i), 4 * (4 * q + j)
    block = images[0, top:top + 4, left:left + 4, c] / 255.0
    expected = (block.mean() - backbones.IMAGENET_MEAN[c]) / backbones.IMAGENET_STD[c]
    assert out[0, c * 16 + 4 * i + j, r, q].item() == pytest.approx(expected, abs=1e-5)
    with pytest.raises(ParamsError, match="no weights"):
        Trunk("pixels", "imagenet", "stride16", "fp32", seed=0)
    # Under bf16 autocast its pooling still runs in float32, and it says so.
    autocast = Trunk("pixels", "auto", "stride16", "bf16", seed=0)
    assert autocast.precision == "fp32" and torch.equal(autocast(images), out)


def test_bf16_features_agree_with_fp32(torch_home):
    images = np.random.default_rng(1).integers(0, 256, (4, 224, 224, 3), dtype=np.uint8)
    fp32 = Trunk("resnet50", "random", "stride16", "fp32", seed=0)(images)
    bf16 = Trunk("resnet50", "random", "stride16", "bf16", seed=0)(images)
    assert not torch.equal(fp32, bf16)  # bf16 really ran
    cosine = torch.nn.functional.cosine_similarity(fp32.flatten(1), bf16.flatten(1)).min()
    assert cosine > 0.99


def test_imagenet_without_the_file_or_network_says_where_to_put_it(torch_home):
    with pytest.raises(ParamsError, match="Put the file at .*mobilenet_v2-7ebf99e0.pth"):
        backbones.build("mobilenet_v2", "imagenet", seed=0)


@pytest.mark.parametrize("precision", ["fp32", "bf16"])
def test_a_trunk_writes_each_pass_in_order_into_one_contiguous_float32_output(torch_home, precision):
    images = np.random.default_rng(4).integers(0, 256, (11, 64, 64, 3), dtype=np.uint8)
    trunk = Trunk("mobilenet_v2", "random", "stride16", precision, seed=0, batch=4)
    out = trunk(images)  # passes of 4, 4 and 3 images
    assert out.dtype == torch.float32 and out.is_contiguous() and tuple(out.shape) == (11, 96, 4, 4)
    with torch.inference_mode(), torch.autocast("cpu", dtype=torch.bfloat16, enabled=precision == "bf16"):
        passes = [trunk.module(trunk.preprocess(images[s:s + 4])).float() for s in (0, 4, 8)]
    assert torch.equal(out, torch.cat(passes))
    with pytest.raises(ValueError, match="no images"):
        trunk(images[:0])


def test_features_encoded_a_batch_of_pairs_at_a_time_equal_the_whole_shard_at_once(torch_home):
    from pickbench.vision.features import PairEncoder, encode_half, pair_stats

    pairs = np.random.default_rng(3).integers(0, 256, (11, 2, 64, 64, 3), dtype=np.uint8)
    trunk = Trunk("mobilenet_v2", "random", "stride16", "fp32", seed=0, batch=4)
    encoder = PairEncoder(trunk, pair_stats(trunk, pairs[:4]), batch_size=4)
    half = encode_half(encoder, pairs, batch_size=4)  # chunks of 4 pairs: 8 images, two whole batches
    assert half.dtype == torch.float16 and torch.equal(half, encoder(pairs).to(torch.float16))
    # What the evaluate stage's encoder gives the heads is what they were trained on, to the bit.
    assert encoder(pairs[:4]).dtype == torch.float32 and torch.equal(encoder(pairs[:4]), half[:4].float())


def test_trunk_recipe_runs_the_vggs_eager_one_image_a_pass_in_fp32():
    fp32, bf16 = backbones.TRUNK_BATCH["fp32"], backbones.TRUNK_BATCH["bf16"]
    assert backbones.trunk_recipe("vgg16", "fp32", 0, True) == (1, False)
    assert backbones.trunk_recipe("vgg19", "fp32", 0, True) == (1, False)
    assert backbones.trunk_recipe("vgg19", "fp32", 4, True) == (4, False)  # a given batch stays, still eager
    assert backbones.trunk_recipe("vgg16", "bf16", 0, True) == (bf16, True)
    assert backbones.trunk_recipe("resnet50", "fp32", 0, True) == (fp32, True)
    assert backbones.trunk_recipe("resnet50", "fp32", 0, False) == (fp32, False)
    assert backbones.trunk_recipe("resnet50", "bf16", 5, True) == (5, True)


def test_features_trunk_builds_the_recipe(torch_home):
    from types import SimpleNamespace

    features = SimpleNamespace(layer="stride16", precision="fp32", compile=True, trunk_batch=0, device="cpu")
    vgg = backbones.features_trunk("vgg16", "random", features, seed=0)
    assert (vgg.batch, vgg.compiled, vgg.precision) == (1, False, "fp32")
    # Any other trunk: the precision's batch, compiled as asked; a given batch replaces the batch only.
    mobilenet = backbones.features_trunk("mobilenet_v2", "random", features, seed=0)
    assert (mobilenet.batch, mobilenet.compiled) == (backbones.TRUNK_BATCH["fp32"], True)
    given = backbones.features_trunk("mobilenet_v2", "random", features, seed=0, batch=3)
    assert (given.batch, given.compiled) == (3, True)
    eager = backbones.features_trunk("mobilenet_v2", "random", SimpleNamespace(**{**vars(features), "compile": False}),
                                     seed=0)
    assert eager.compiled is False


@pytest.mark.parametrize("flags,auto", [({"avx2", "amx_bf16", "avx512_bf16"}, "bf16"), ({"avx2", "avx512_bf16"}, "bf16"),
                                        ({"avx2", "avx512f"}, "fp32"), (set(), "fp32")])
def test_precision_auto_follows_the_cpu_flags_and_a_given_precision_is_kept(monkeypatch, flags, auto):
    monkeypatch.setattr(machine, "cpu", lambda: ("a cpu", flags))
    assert machine.resolve_precision("auto") == auto
    assert machine.resolve_precision("fp32") == "fp32" and machine.resolve_precision("bf16") == "bf16"


def test_device_auto_is_the_gpu_where_torch_sees_one_and_cuda_without_one_is_refused():
    has_gpu = torch.cuda.is_available()
    assert machine.resolve_device("auto") == ("cuda" if has_gpu else "cpu") and machine.resolve_device("cpu") == "cpu"
    if has_gpu:
        assert machine.resolve_device("cuda") == "cuda"
    else:
        with pytest.raises(ParamsError, match="device: cuda, and torch sees no CUDA GPU on this machine .* auto or "):
            machine.resolve_device("cuda")


def test_on_a_gpu_a_trunk_runs_eager_at_the_gpu_batch():
    assert backbones.trunk_recipe("resnet50", "auto", 0, True, "cuda") == (backbones.GPU_TRUNK_BATCH, False)
    assert backbones.trunk_recipe("resnet50", "auto", 8, True, "cuda") == (8, False)
