"""features@<task>-<backbone>: the frozen trunk over every stereo pair -> data/features/<task>/<backbone>/."""

from pickbench.core import config, store
from pickbench.vision import features
from pickbench.vision.backbones import params_trunk
from stages._main import run


def main(task: str, backbone: str) -> None:
    params = config.load(["seed", "features", "backbones"], backbones=(backbone,))
    f = params.features
    trunk = params_trunk(backbone, params)
    meta = {"task": task, "backbone": backbone, "weights": trunk.weights_used, "layer": f.layer,
            "precision": trunk.precision, "fingerprint": trunk.fingerprint}
    metrics = features.extract(f"data/demos/{task}", f"data/features/{task}/{backbone}", trunk, f.batch_size,
                               f.scale_images, meta)
    store.write_metrics(f"reports/metrics/features/{task}-{backbone}.json", metrics)
    print(f"features {task}-{backbone}: {metrics['weights']} weights, {metrics['feature_shape']} "
          f"{metrics['precision']}, {metrics['images_per_second']:.1f} images/s")


if __name__ == "__main__":
    run(main, "python -m stages.features <task> <backbone>", args=("task", "backbone"))
