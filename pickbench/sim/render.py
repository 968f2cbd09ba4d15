"""Which of pybullet's renderers draws a physics client's pictures: TinyRenderer (pybullet's own, on the CPU) or
the EGL renderer plugin shipped in the pybullet wheel (OpenGL through EGL: a GPU's driver, or Mesa's llvmpipe on
a machine without one).

A client with the plugin loaded renders every picture through it, whatever getCameraImage's renderer flag says,
so the renderer is a property of the client: world.connect loads it, and a camera checks that its client renders
the way its params say. The plugin's pixels differ from TinyRenderer's (other shading), and may differ between
OpenGL implementations, so `camera.renderer` is a param and the implementation is recorded in the metrics.
"""
from __future__ import annotations

import contextlib
import functools
import importlib.util
import os
import subprocess
import sys

import pybullet as p

from pickbench.core.errors import ParamsError
from pickbench.core.schema import RENDERERS

FLAGS = {"tiny": p.ER_TINY_RENDERER, "egl": p.ER_BULLET_HARDWARE_OPENGL}
# The plugin's first two pictures in a client come out in other shading than every later one (measured on
# llvmpipe): load draws them, so that a scene's first picture is like its others.
WARM_UP_RENDERS = 2
_PROBE = """
import importlib.util, pybullet as p
client = p.connect(p.DIRECT)
print("plugin id", p.loadPlugin(importlib.util.find_spec("eglRenderer").origin, "_eglRendererPlugin",
                                physicsClientId=client))
"""
_egl_clients: set[int] = set()


@contextlib.contextmanager
def _quiet():
    """The plugin prints its OpenGL strings and device choice from C on load, and a line on disconnect: keep
    them off the stage's output (egl_implementation has already checked that it loads)."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = {fd: os.dup(fd) for fd in (1, 2)}
    try:
        with open(os.devnull, "w") as devnull:
            for fd in saved:
                os.dup2(devnull.fileno(), fd)
        yield
    finally:
        for fd, copy in saved.items():
            os.dup2(copy, fd)
            os.close(copy)


@functools.cache
def egl_implementation() -> str:
    """The OpenGL renderer the EGL plugin runs on here (its GL_RENDERER string, say 'llvmpipe (LLVM 15.0.6, 256
    bits)'), found once per process in a child process, because the plugin ends the process that loads it where
    EGL does not work. Raises ParamsError with what to do where it cannot load."""
    if importlib.util.find_spec("eglRenderer") is None:
        raise ParamsError("camera.renderer: egl needs pybullet's EGL renderer plugin (eglRenderer), which this "
                          "pybullet build does not have; use camera.renderer: tiny")
    try:
        probe = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True, timeout=120)
    except subprocess.TimeoutExpired:
        probe = None
    lines = [] if probe is None else probe.stdout.splitlines()
    loaded = any(line.startswith("plugin id") and int(line.split()[-1]) >= 0 for line in lines)
    if not loaded:
        said = "it did not answer in 120 s" if probe is None else (
            (probe.stdout + probe.stderr).strip().splitlines() or ["no message"])[-1]
        raise ParamsError(f"camera.renderer: egl, but pybullet's EGL renderer plugin does not load on this machine "
                          f"({said}). It needs an EGL library: a GPU's driver, or Mesa's (Debian and Ubuntu: "
                          f"apt install libegl1 libegl-mesa0). Use camera.renderer: tiny to render on the CPU.")
    names = [line.split("=", 1)[1] for line in lines if line.startswith("GL_RENDERER=")]
    return names[0] if names else "unknown"


def description(renderer: str) -> str:
    """What draws the pictures, for the metrics: 'tiny', or 'egl: ' and the OpenGL renderer."""
    return renderer if renderer == "tiny" else f"egl: {egl_implementation()}"


def load(client: int, renderer: str) -> None:
    """Make `client` render with `renderer` (one of RENDERERS); right after the client connects."""
    if renderer not in RENDERERS:
        raise ParamsError(f"camera.renderer: unknown renderer {renderer!r}; valid: {', '.join(RENDERERS)}")
    if renderer == "tiny":
        return
    egl_implementation()
    with _quiet():
        plugin = p.loadPlugin(importlib.util.find_spec("eglRenderer").origin, "_eglRendererPlugin",
                              physicsClientId=client)
        if plugin < 0:
            raise ParamsError("camera.renderer: egl, but pybullet's EGL renderer plugin did not load; use "
                              "camera.renderer: tiny")
        for _ in range(WARM_UP_RENDERS):
            p.getCameraImage(8, 8, physicsClientId=client)
    _egl_clients.add(client)


def flag(client: int, renderer: str) -> int:
    """getCameraImage's renderer flag for a camera of `renderer` in `client`; an error where the client does not
    render that way (its plugin would draw a TinyRenderer camera's picture, or TinyRenderer an EGL camera's)."""
    if (client in _egl_clients) != (renderer == "egl"):
        actual = "egl" if client in _egl_clients else "tiny"
        raise RuntimeError(f"a camera of renderer {renderer!r} in physics client {client}, which renders with "
                           f"{actual!r}: connect the client with world.connect(renderer={renderer!r})")
    return FLAGS[renderer]


def disconnect(client: int) -> None:
    """Disconnect a client, quietly where it has the plugin."""
    if client in _egl_clients:
        _egl_clients.discard(client)
        with _quiet():
            p.disconnect(client)
    else:
        p.disconnect(client)
