"""The params contract: params.yaml is what conf/ composes, and bad params stop with a clear message."""
from __future__ import annotations

import subprocess
import sys

import pytest
import yaml

from pickbench.core import config, schema
from pickbench.core.errors import ParamsError


def test_committed_params_are_what_conf_composes(root, paper_params):
    committed = yaml.safe_load((root / "params.yaml").read_text())
    assert committed == yaml.safe_load(paper_params.read_text()), \
        "params.yaml differs from conf/: run 'make params' and commit it"
    assert committed["profile"] == "paper"


def test_tiny_profile_overrides_counts(root, tmp_path):
    from pickbench.core.params import compose

    compose(root, ["profile=tiny"], tmp_path / "params.yaml")
    tiny = yaml.safe_load((tmp_path / "params.yaml").read_text())
    assert tiny["profile"] == "tiny"
    assert tiny["demos"]["guide_pick"]["episodes"] < 50

    # Every value the profile sets, however deep, is the composed one.
    def leaves(tree, path=()):
        for key, value in tree.items():
            yield from leaves(value, path + (key,)) if isinstance(value, dict) else [(path + (key,), value)]

    profile = yaml.safe_load((root / "conf" / "profile" / "tiny.yaml").read_text())
    assert len(list(leaves(profile))) > 10
    for path, value in leaves(profile):
        composed = tiny
        for key in path:
            composed = composed[key]
        assert composed == value, f"{'.'.join(path)}: the tiny profile says {value!r}, params.yaml {composed!r}"


def test_every_section_parses(paper_params):
    params = config.load(list(schema.SECTIONS), paper_params, backbones=schema.BACKBONES)
    assert params.train.guide_pick.pick_head in ("paper", "projection")
    assert set(params.backbones) == set(schema.BACKBONES)


@pytest.mark.parametrize("given, seeds", [(3, (0, 1, 2)), ([4, 1], (4, 1)), (1, (0,))])
def test_train_seeds_are_a_count_or_a_list(paper_params, tmp_path, given, seeds):
    path = _edited(paper_params, tmp_path, lambda d: d["train"].update(seeds=given))
    assert config.load(["train"], path).train.seeds == seeds


def _edited(paper_params, tmp_path, edit):
    data = yaml.safe_load(paper_params.read_text())
    edit(data)
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize("edit, sections, words", [
    (lambda d: d["train"]["guide_pick"].update(lrr=0.1), ["train"], ["train.guide_pick.lrr", "unknown key", "lr"]),
    (lambda d: d["train"]["guide_pick"].update(lr="fast"), ["train"], ["train.guide_pick.lr", "number"]),
    (lambda d: d["demos"]["guide_pick"].update(episodes=-3), ["demos"], ["demos.guide_pick.episodes", "range"]),
    (lambda d: d["demos"]["guide_pick"].update(noise_prob=1.5), ["demos"], ["noise_prob", "range"]),
    (lambda d: d["features"].update(layer="middle"), ["features"], ["features.layer", "final", "stride16"]),
    (lambda d: d["guide_pick"].update(objects=["duck", "teapot"]), ["guide_pick"], ["teapot", "duck"]),
    (lambda d: d["guide_pick"].update(objects=[]), ["guide_pick"], ["guide_pick.objects", "non-empty"]),
    (lambda d: d.update(trian={}), ["train"], ["trian", "unknown section"]),
    (lambda d: d["demos"]["guide_pick"].pop("shard_size"), ["demos"], ["demos.guide_pick.shard_size", "missing"]),
    (lambda d: d["cobot_grasp"].update(seen=[]), ["cobot_grasp"], ["cobot_grasp.seen", "non-empty"]),
    (lambda d: d["cobot_grasp"].update(objects_min=3, objects_max=1), ["cobot_grasp"], ["objects_min", "objects_max"]),
    (lambda d: d["evaluate"]["cobot_grasp"].update(unseen_episodes=-1), ["evaluate"], ["unseen_episodes", "range"]),
    (lambda d: d["train"].update(seeds=0), ["train"], ["train.seeds", "count of at least 1"]),
    (lambda d: d["train"].update(seeds=[0, 2, 0]), ["train"], ["train.seeds", "twice"]),
    (lambda d: d["train"].update(seeds=[1, -1]), ["train"], ["train.seeds[1]", "range"]),
    (lambda d: d["cobot_grasp_physics"]["moves"].update(lifted_hold=0.1), ["cobot_grasp_physics"],
     ["cobot_grasp_physics.moves.lifted_hold", "range", "0.25"]),
    (lambda d: d["cobot_grasp_physics"].update(solver_iterations=25.5), ["cobot_grasp_physics"],
     ["cobot_grasp_physics.solver_iterations", "whole number"]),
    (lambda d: d["train"]["cobot_grasp"].update(heads=["paper-fixed"]), ["train"],
     ["train.cobot_grasp.heads", "projection-rotation"]),
    (lambda d: d["train"]["cobot_grasp"].update(mapping="learned"), ["train"], ["mapping", "paper", "projection"]),
    (lambda d: d["guide_pick"]["camera"].update(renderer="opengl"), ["guide_pick"],
     ["guide_pick.camera.renderer", "tiny, egl"]),
    (lambda d: d["cobot_grasp_hard"]["world"]["camera"].update(renderer="egl"), ["cobot_grasp_hard"],
     ["cobot_grasp_hard", "look.lighting", "cobot_grasp.camera.renderer: tiny"]),
])
def test_bad_params_are_refused_with_the_key_and_what_is_valid(paper_params, tmp_path, edit, sections, words):
    path = _edited(paper_params, tmp_path, edit)
    with pytest.raises(ParamsError) as error:
        config.load(sections, path)
    for word in words:
        assert word in str(error.value)


def test_unknown_backbone_in_params_is_refused(paper_params, tmp_path):
    path = _edited(paper_params, tmp_path, lambda d: d["backbones"].update(alexnet={"weights": "auto"}))
    with pytest.raises(ParamsError, match="alexnet.*valid: resnet50"):
        config.load(["backbones"], path, backbones=("vgg19",))


@pytest.mark.parametrize("args, words", [
    (["stages.features", "guide_pick", "alexnet"], ["unknown backbone 'alexnet'", "vgg19"]),
    (["stages.demos", "pick_guide"], ["unknown task 'pick_guide'", "guide_pick", "cobot_grasp"]),
    (["stages.train", "guide_pick"], ["usage"]),
])
def test_stage_refuses_unknown_names_without_a_traceback(root, args, words):
    done = subprocess.run([sys.executable, "-m", *args], cwd=root, capture_output=True, text=True)
    assert done.returncode != 0
    for word in words:
        assert word in done.stderr
    assert "Traceback" not in done.stderr


def test_object_names_cover_pybullet_data_and_files_of_ones_own_and_others_are_refused(paper_params, tmp_path,
                                                                                        monkeypatch):
    from pickbench.core import catalogue

    own = tmp_path / "mine" / "box.urdf"
    own.parent.mkdir()
    own.write_text('<robot name="box"><link name="box"><inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" '
                   'ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial><collision><geometry><box size="0.04 0.04 '
                   '0.04"/></geometry></collision></link></robot>')
    monkeypatch.chdir(tmp_path)  # a file of one's own is named from the repository's root: the working folder
    for name, urdf in (("random_042", "random_urdfs/042/042.urdf"), ("teddy_vhacd", "teddy_vhacd.urdf"),
                       ("objects/mug", "objects/mug.urdf"), ("lego", "lego/lego.urdf"),
                       ("mine/box.urdf", str(own))):
        assert catalogue.kind(name).urdf == catalogue.data_path(urdf), name
    assert catalogue.kind("duck") is catalogue.BUILT["duck"]
    path = _edited(paper_params, tmp_path, lambda d: d["cobot_grasp"].update(wide=["random_042", "mine/box.urdf"]))
    assert config.load(["cobot_grasp"], path).cobot_grasp.wide == ("random_042", "mine/box.urdf")
    for wrong, words in ((["duk"], ["cobot_grasp.wide[0]", "'duk' names no object", "did you mean 'duck'",
                                    "random_000 to random_999"]),
                         (["random_1000"], ["'random_1000' names no object"]),
                         (["mine/ball.urdf"], ["cobot_grasp.wide[0]", "no such file: 'mine/ball.urdf'"])):
        path = _edited(paper_params, tmp_path, lambda d: d["cobot_grasp"].update(wide=wrong))
        with pytest.raises(ParamsError) as error:
            config.load(["cobot_grasp"], path)
        for word in words:
            assert word in str(error.value), (wrong, str(error.value))