"""One training loop for every head: Adam, shuffled mini-batches, early stopping on held-out data; the check
that a head's features and demos belong together; and the metrics of a pair's trainings over its seeds."""
from __future__ import annotations

import copy
import math
import time

import torch

from pickbench.core import seeding
from pickbench.core.errors import DataError, TrainingError
from pickbench.core.progress import Progress


def check_made_from(features: dict, demos: dict, features_dir, demos_dir) -> None:
    """Stop unless the features (manifest) were extracted from exactly these demos (manifest): every head trains
    on features and demo labels side by side, sample for sample."""
    if features.get("demos_shards") != [entry["sha256"] for entry in demos["shards"]]:
        raise DataError(f"{features_dir} was made from other demos ({features.get('demos_samples')} samples, "
                        f"{demos_dir} has {demos['samples']}); rerun the features stage")


def step(optimiser: torch.optim.Optimizer, loss: torch.Tensor, where: str, lr_key: str, lr: float) -> float:
    """One optimiser step on `loss`, refused when the loss is NaN or exploded; returns the loss."""
    if not torch.isfinite(loss) or loss.item() > 1e6:
        raise TrainingError(f"{where}: the loss became {loss.item()}; lower {lr_key} (now {lr}) or check the "
                            f"features for NaN")
    optimiser.zero_grad()
    loss.backward()
    optimiser.step()
    return loss.item()


def fit(model: torch.nn.Module, parameters, batch_loss, held_out_loss, n_train: int, *, epochs: int, patience: int,
        batch_size: int, lr: float, weight_decay: float, generator: torch.Generator, desc: str) -> dict:
    """Train `parameters` of `model` on batch_loss(indices); keep the weights with the lowest held_out_loss()."""
    optimiser = torch.optim.Adam(parameters, lr=lr, weight_decay=weight_decay)
    best, best_state, stale, seconds = math.inf, copy.deepcopy(model.state_dict()), 0, []
    history = []
    bar = Progress(range(epochs), desc=desc, unit="epoch")
    # Dropout draws its masks from torch's global generator: seed that from this head's own generator for the
    # loop and restore it afterwards, so that the result never depends on what ran before in the process.
    with seeding.torch_init(int(torch.randint(0, 2**62, (1,), generator=generator))):
        for epoch in bar:
            model.train()
            start = time.perf_counter()
            total = 0.0
            for batch in torch.randperm(n_train, generator=generator).split(batch_size):
                total += step(optimiser, batch_loss(batch), f"{desc}: epoch {epoch + 1}", "train.*.lr", lr) * len(batch)
            seconds.append(time.perf_counter() - start)
            model.eval()
            with torch.no_grad():
                held = float(held_out_loss())
            if not math.isfinite(held):  # else no epoch would count as best and the untrained weights would stay
                raise TrainingError(f"{desc}: epoch {epoch + 1}: the held-out loss became {held}; lower train.*.lr "
                                    f"(now {lr}) or check the features for NaN")
            history.append({"epoch": epoch + 1, "train_loss": total / n_train, "held_out_loss": held})
            bar.set_postfix(train=f"{total / n_train:.4f}", held_out=f"{held:.4f}")
            if held < best - 1e-7:
                best, best_state, stale = held, copy.deepcopy(model.state_dict()), 0
            else:
                stale += 1
                if stale >= patience:
                    break
    model.load_state_dict(best_state)
    return {"epochs": len(history), "best_held_out_loss": best, "epoch_seconds": sum(seconds) / len(seconds),
            "history": history}


def _mean(values: list):
    """The value where all agree; else the mean of numbers (and, key by key or item by item, of equally shaped
    dicts and lists of them); else the list of each seed's."""
    first = values[0]
    if all(v == first for v in values):
        return first
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return sum(values) / len(values)
    if all(isinstance(v, dict) and v.keys() == first.keys() for v in values):
        return {k: _mean([v[k] for v in values]) for k in first}
    if all(isinstance(v, list) and len(v) == len(first) for v in values) and first:
        return [_mean([v[i] for v in values]) for i in range(len(first))]
    return values


def over_seeds(by_seed: dict[int, dict]) -> dict:
    """A pair's train metrics: each key the mean over its training seeds (labels kept), and `by_seed`, a list
    of {seed, ...that seed's metrics} in the order trained."""
    return {**_mean(list(by_seed.values())), "seeds": list(by_seed),
            "by_seed": [{"seed": run, **m} for run, m in by_seed.items()]}
