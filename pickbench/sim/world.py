"""A pybullet physics client in DIRECT mode with the settings every task uses."""
from __future__ import annotations

import pybullet as p

from pickbench.sim import render

TIME_STEP = 1.0 / 240.0
SOLVER_ITERATIONS = 80




def connect(renderer: str = "tiny") -> int:
    """A new headless physics client with gravity, the time step and solver settings set, whose pictures
    `renderer` draws (render.RENDERERS)."""
    client = p.connect(p.DIRECT)
    render.load(client, renderer)
    reset(client)
    return client


def reset(client: int, solver_iterations: int = SOLVER_ITERATIONS) -> None:
    """Empty the client's world (every body and constraint, the solver's state) and set gravity, the time step and
    the solver's iterations again: a world built on it afterwards is as in a new client."""
    p.resetSimulation(physicsClientId=client)
    p.setGravity(0, 0, -9.81, physicsClientId=client)
    p.setTimeStep(TIME_STEP, physicsClientId=client)
    p.setPhysicsEngineParameter(numSolverIterations=solver_iterations, physicsClientId=client)


def disconnect(client: int) -> None:
    if p.isConnected(client):
        render.disconnect(client)


def seconds_to_steps(seconds: float) -> int:
    return max(1, int(round(seconds / TIME_STEP)))


def eased_fractions(seconds: float):
    """How far along a motion of `seconds` is after each physics step, 0 < s <= 1, eased in and out (smoothstep)."""
    steps = seconds_to_steps(seconds)
    for i in range(1, steps + 1):
        s = i / steps
        yield s * s * (3 - 2 * s)
