"""This machine's CPU: its model and flags; the device and the precision `auto` resolve to on it.

Device and precision are decided from what the machine has (a CUDA GPU, the CPU's flags), never from timings, so
the same machine class always runs the same recipe.
"""
from __future__ import annotations

import platform
from pathlib import Path

from pickbench.core.errors import ParamsError


def cpu() -> tuple[str, set[str]]:
    """This CPU's model name and flags, from /proc/cpuinfo (unknown and none where it cannot be read)."""
    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
    except OSError:
        return platform.processor() or "unknown", set()
    field = {key.strip(): value.strip() for key, _, value in (line.partition(":") for line in lines)}
    return field.get("model name", platform.processor() or "unknown"), set(field.get("flags", "").split())


def cpu_has_bf16() -> bool:
    """Native bf16 on this CPU (AVX-512 BF16 or AMX): decided from the CPU's flags, never from timings."""
    return bool({"avx512_bf16", "amx_bf16"} & cpu()[1])


def resolve_device(device: str) -> str:
    """`auto`: cuda where torch sees a CUDA GPU, else cpu. `cuda` without one stops with a message."""
    import torch

    if device == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    if device == "cuda" and not torch.cuda.is_available():
        raise ParamsError("device: cuda, and torch sees no CUDA GPU on this machine (torch.cuda.is_available() "
                          "is False); set it to auto or cpu")
    return device


def resolve_precision(precision: str, device: str = "cpu") -> str:
    """`auto` on a resolved device: bf16 where it is native (AVX-512 BF16 or AMX; a GPU that has it), else fp32."""
    if precision != "auto":
        return precision
    if device == "cuda":
        import torch

        return "bf16" if torch.cuda.is_bf16_supported() else "fp32"
    return "bf16" if cpu_has_bf16() else "fp32"


def machine_class(flags: set[str]) -> str:
    """The kind of CPU as far as the recipe goes: 'amx', 'avx512_bf16', 'avx512' or 'avx2' ('other' below)."""
    for name, flag in (("amx", "amx_bf16"), ("avx512_bf16", "avx512_bf16"), ("avx512", "avx512f"),
                       ("avx2", "avx2")):
        if flag in flags:
            return name
    return "other"
