"""Typed settings from params.yaml: each stage loads only the sections it reads.

A misspelt key, an unknown task, backbone or object, a value of the wrong type or out of range stops with a
message that names the key and what would be valid (robomimic's locked config, without its 400 lines).
The library never reads params.yaml itself: stages call `load` and hand the typed settings on.
"""
from __future__ import annotations

import dataclasses
import difflib
import os
import types
import typing
from pathlib import Path

import yaml

from pickbench.core import catalogue
from pickbench.core.errors import ParamsError
from pickbench.core.schema import BACKBONES, SECTIONS, Backbone, fail
from pickbench.tasks import TASKS

# ---- parsing -----------------------------------------------------------------------------------------------

def did_you_mean(name, valid) -> str:
    """" (did you mean 'x'?)" for the valid name closest to a misspelt one, or nothing where none is close."""
    close = difflib.get_close_matches(str(name), [str(v) for v in valid], n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _parse_value(kind, value, key: str, meta):
    origin = typing.get_origin(kind)
    if dataclasses.is_dataclass(kind):
        return _parse_dataclass(kind, value, key)
    if origin is tuple:
        if meta.get("count") and isinstance(value, int) and not isinstance(value, bool):
            if value < 1:
                fail(key, f"expected a count of at least 1 or a list, got {value}")
            value = list(range(value))
        if not isinstance(value, list) or not value:
            fail(key, f"expected a non-empty list, got {value!r}")
        item = typing.get_args(kind)[0]
        return tuple(_parse_value(item, v, f"{key}[{i}]", meta) for i, v in enumerate(value))
    if kind is bool:
        if not isinstance(value, bool):
            fail(key, f"expected true or false, got {value!r}")
        return value
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            fail(key, f"expected a whole number, got {value!r}")
    elif kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            fail(key, f"expected a number, got {value!r}")
        value = float(value)
        if value != value:
            fail(key, "expected a number, got NaN")
    elif kind is str:
        if not isinstance(value, str):
            fail(key, f"expected a string, got {value!r}")
    if meta.get("objects") and not catalogue.exists(value):
        fail(key, f"no such file: {value!r} (from {os.getcwd()})" if value.endswith(".urdf") else
             f"{value!r} names no object{did_you_mean(value, catalogue.BUILT)}; {catalogue.NAMES_HELP}")
    choices = meta.get("choices")
    if choices and value not in choices:
        fail(key, f"{value!r} is not one of the valid choices{did_you_mean(value, choices)}: "
                  f"{', '.join(map(str, choices))}")
    low, high = meta.get("min"), meta.get("max")
    if low is not None and value < low or high is not None and value > high:
        fail(key, f"{value!r} is out of range; valid: {low} to {high}")
    return value


def _parse_dataclass(cls, data, key: str):
    if not isinstance(data, dict):
        fail(key, f"expected a mapping of settings, got {data!r}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        fail(f"{key}.{unknown[0]}", f"unknown key{did_you_mean(unknown[0], fields)}; valid keys of {key}: "
                                    f"{', '.join(fields)}")
    missing = [name for name in fields if name not in data]
    if missing:
        fail(f"{key}.{missing[0]}", f"missing; {key} needs: {', '.join(fields)}")
    values = {name: _parse_value(hints[name], data[name], f"{key}.{name}", fields[name].metadata)
              for name in fields}
    return cls(**values)


def _parse_backbones(data, names) -> dict[str, Backbone]:
    if not isinstance(data, dict):
        fail("backbones", f"expected a mapping from backbone name to settings, got {data!r}")
    unknown = sorted(set(data) - set(BACKBONES))
    if unknown:
        fail(f"backbones.{unknown[0]}", f"unknown backbone{did_you_mean(unknown[0], BACKBONES)}; valid: "
                                        f"{', '.join(BACKBONES)}")
    out = {}
    for name in names:
        if name not in data:
            fail(f"backbones.{name}", "missing settings for this backbone")
        out[name] = _parse_dataclass(Backbone, data[name], f"backbones.{name}")
    return out


def check_task(task: str) -> str:
    if task not in TASKS:
        raise ParamsError(f"unknown task {task!r}{did_you_mean(task, TASKS)}; valid tasks: {', '.join(TASKS)}")
    return task


def check_backbone(backbone: str) -> str:
    if backbone not in BACKBONES:
        raise ParamsError(f"unknown backbone {backbone!r}{did_you_mean(backbone, BACKBONES)}; valid backbones: "
                          f"{', '.join(BACKBONES)}")
    return backbone


def read(path: str | Path = "params.yaml") -> dict:
    path = Path(path)
    if not path.exists():
        raise ParamsError(f"{path} is missing: run 'make params' to compose it from conf/")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise ParamsError(f"{path} is not valid YAML: {error}") from None
    if not isinstance(data, dict):
        raise ParamsError(f"{path} must be a mapping of sections; valid sections: {', '.join(SECTIONS)}")
    unknown = sorted(set(data) - set(SECTIONS))
    if unknown:
        raise ParamsError(f"params: {unknown[0]}: unknown section{did_you_mean(unknown[0], SECTIONS)}; valid "
                          f"sections: {', '.join(SECTIONS)}")
    return data


def check_all(path: str | Path = "params.yaml") -> None:
    """Every section of params.yaml and every backbone's block, checked: the pipeline's first stage."""
    load(list(SECTIONS), path, backbones=BACKBONES)


def load(sections: list[str], path: str | Path = "params.yaml", backbones: tuple[str, ...] = ()) -> types.SimpleNamespace:
    """The named sections of params.yaml, parsed and checked; `backbones` selects which backbone blocks to read."""
    data = read(path)
    out = {}
    for name in sections:
        if name not in data:
            fail(name, f"missing section; params.yaml has: {', '.join(data)}")
        kind = SECTIONS[name]
        if name == "backbones":
            out[name] = _parse_backbones(data[name], backbones)
        elif dataclasses.is_dataclass(kind):
            out[name] = _parse_dataclass(kind, data[name], name)
        else:
            out[name] = _parse_value(kind, data[name], name, {"min": 0} if kind is int else {})
    return types.SimpleNamespace(**out)
