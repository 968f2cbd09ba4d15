"""The report's shared pieces: percentages and table cells (pooled and per training seed), rankings, the metrics a
task's section reads, and figures saved atomically (matplotlib without a display)."""
from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from pickbench.core import store  # noqa: E402

# What every interval of a success rate in the report is (pickbench.core.stats.seed_interval).
INTERVAL = "95 % interval over training seeds and trials"


def percent(value: float, decimals: int) -> str:
    return f"{100 * value:.{decimals}f} %"


def same_or_each(values: list[str]) -> str:
    return values[0] if len(set(values)) == 1 else " / ".join(values)


def cell(entry: dict, decimals: int) -> str:
    wins = round(entry["success_rate"] * entry["trials"])
    low, high = entry["ci95"]
    return f"{wins}/{entry['trials']} = {percent(entry['success_rate'], decimals)} [{100 * low:.0f}-{100 * high:.0f}]"


def p_text(p: float) -> str:
    return "p < 0.001" if p < 0.001 else f"p = {p:.3f}"


def seed_rates(entry: dict) -> str:
    """Each training seed's success in percent, in seed order: '67 / 100'."""
    return " / ".join(f"{100 * s['success_rate']:.0f}" for s in entry["by_seed"])


def seed_cell(entry: dict) -> str:
    """seed_rates with its unit: '67 / 100 %'."""
    return seed_rates(entry) + " %"


def seeds_text(entry: dict) -> str:
    """The training seeds of an evaluation, as the per-seed columns list them: '0 / 1'."""
    return " / ".join(str(s["seed"]) for s in entry["by_seed"])


def load_metrics(root: Path, task: str, backbones) -> dict:
    m = root / "reports" / "metrics"
    out = {"demos": store.read_json(m / "demos" / f"{task}.json", "demos metrics")}
    for stage in ("features", "train", "evaluate"):
        out[stage] = {b: store.read_json(m / stage / f"{task}-{b}.json", f"{stage} metrics") for b in backbones}
    return out


def ranked_by_success(evaluate: dict) -> list[str]:
    """A task's backbones by success of the evaluated head, best first (ties keep the matrix's order)."""
    return sorted(evaluate, key=lambda b: -evaluate[b]["success_rate"])


def shared_ranks(rates: dict[str, float]) -> dict[str, int]:
    """Rank 1 for the best rate; ties share the better rank (two firsts, then third)."""
    return {b: 1 + sum(rates[o] > rates[b] for o in rates) for b in rates}


def order_text(ranked: list[str], rates: dict[str, float]) -> str:
    """Backbones best first, '>' between different rates and '=' between ties."""
    return ranked[0] + "".join(f" {'=' if rates[b] == rates[a] else '>'} {b}" for a, b in zip(ranked, ranked[1:]))


def save_figure(fig, path: Path) -> None:
    fig.tight_layout()
    png = io.BytesIO()
    fig.savefig(png, format="png", dpi=110)
    plt.close(fig)
    store.atomic_write_bytes(path, png.getvalue())


def features_table(feats: dict, ranked: list[str], maps: str) -> list[str]:
    """The features stage's weights, layer, map shape (of `maps`: what the two slots hold), precision and rate."""
    lines = [f"| backbone | weights | layer | feature map ({maps}) | precision | images / s |",
             "|---|---|---|---|---|---|"]
    for b in ranked:
        f = feats[b]
        lines.append(f"| {b} | {f['weights']} | {f['layer']} | {' x '.join(map(str, f['feature_shape']))} | "
                     f"{f['precision']}{' compiled' if f['compiled'] else ''} | {f['images_per_second']:.1f} |")
    return lines + [""]
