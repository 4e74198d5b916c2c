"""``load_mechanism(MODEL)``: any model file loopdyn accepts, as an assembled mechanism.

MODEL is an MJCF file (``.xml``), a URDF with loop closures (``robot.yaml`` beside it,
or ``loops=`` a YAML file), a mechanism file (``.json``, ``loopdyn-mechanism/1``), or
anything a version-1 ROBOT argument is (a shipped name, a ``.toml``, an assembly):
those become mechanisms through :mod:`loopdyn.mechanism.stewart`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..loading import model_kind
from ..spatial import Array
from . import kinematics as kin
from .model import Mechanism, MechanismSpec, Task, build


@dataclass(frozen=True)
class Assembled:
    """A mechanism with its home configuration ``q_home`` (every loop closed to 1e-12)
    and the ``correction`` (per velocity coordinate) that closing them took from the
    file's start pose."""

    mech: Mechanism
    q_home: Array
    correction: Array


def mechanism_spec(model: str | Path, *, loops: str | Path | None = None) -> MechanismSpec:
    """The spec of MODEL (not yet checked or assembled)."""
    kind = model_kind(model, loops)
    if kind == "mjcf":
        from .mjcf import load_mjcf

        return load_mjcf(Path(str(model)))
    if kind == "urdf-loops":
        from .urdf_loops import load_urdf_loops

        return load_urdf_loops(Path(str(model)), None if loops is None else Path(str(loops)))
    if kind == "mechanism":
        from .files import read_mechanism_file

        return read_mechanism_file(Path(str(model)))
    if kind == "stewart-legs":
        from ..loading import load_description
        from .stewart import description_spec

        return description_spec(load_description(model))
    from ..loading import load
    from .stewart import stewart_spec

    return stewart_spec(load(model))


def parse_task(text: str) -> Task:
    """``FRAME[:MASK]`` of ``--task``."""
    frame, _, mask = text.partition(":")
    if not frame:
        raise InputError(None, "--task", f"expected FRAME[:MASK], got {text!r}")
    return Task(frame, mask or "xyzrpy")


def load_mechanism(model: str | Path | MechanismSpec, *, loops: str | Path | None = None,
                   task: Task | str | None = None) -> Assembled:
    """MODEL as a mechanism, checked and assembled at its home.

    The home: the actuated joints' values the file gives (or the task pose), the other
    joints solved from the file's start pose; without a home, the loops are closed from
    the start pose by the least-norm correction.

    Raises:
        InputError: A malformed file; unknown names (the nearest ones given).
        ClosureError: The loops cannot be closed (the closure and its distance named).
    """
    if isinstance(task, str):
        task = parse_task(task)
    elif task is not None and not isinstance(task, Task):
        raise InputError(None, "task", f"expected a Task or 'FRAME[:MASK]', got {task!r}")
    spec = model if isinstance(model, MechanismSpec) else mechanism_spec(model, loops=loops)
    if task is not None:
        spec = dataclasses.replace(spec, task=task)
    mech = build(spec)
    s = kin.Scratch.of(mech)
    if spec.home is not None:  # hold the actuated joints named, solve the rest
        joints = dataclasses.replace(mech, task=None, task_id=-1)
        u = kin.joint_values(joints, mech.q_guess)
        for k, name in enumerate(mech.actuated):
            u[k] = spec.home.get(name, u[k])
        q, corr = kin.assemble(joints, s, u=u)
    elif spec.home_pose is not None:
        if mech.task is None:
            raise InputError(mech.source, "home", "a home pose needs a task frame")
        u = np.asarray(spec.home_pose, dtype=float)[mech.task_rows]
        q, corr = kin.assemble(mech, s, u=u)
    else:
        q, corr = kin.assemble(mech, s)
    kin.check_task(mech, s, q)
    return Assembled(mech, q, corr)
