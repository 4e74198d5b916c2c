"""``load_mechanism(MODEL)``: any model file loopdyn accepts, as an assembled mechanism.

MODEL is an MJCF file (``.xml``), a URDF with loop closures (``robot.yaml`` beside it,
or ``loops=`` a YAML file), a mechanism file (``.json``, ``loopdyn-mechanism/1``), or
anything a version-1 ROBOT argument is (a shipped name, a ``.toml``, an assembly):
those become mechanisms through :mod:`loopdyn.mechanism.stewart`.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from ..errors import InputError
from ..loading import model_kind
from ..model.assembled import Assembled
from .assembly import assemble_spec
from .model import MechanismSpec, Task

__all__ = ["Assembled", "assemble_spec", "load_mechanism", "mechanism_spec", "parse_task"]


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
                   task: Task | str | None = None, base: str | None = None,
                   lock: tuple[str, ...] | list[str] = (),
                   actuated: tuple[str, ...] | list[str] = (),
                   contacts: str | tuple = ()) -> Assembled:
    """MODEL as a mechanism, checked and assembled at its home.

    The home: the actuated joints' values the file gives (or the task pose), the other
    joints solved from the file's start pose; without a home, the loops are closed from
    the start pose by the least-norm correction. ``base``: ``"fixed"`` welds a floating
    base to the world at its home pose (:mod:`loopdyn.mechanism.base`; a floating base
    is refused otherwise); None: as the file says. ``lock``: joints held at their home
    values (a compliant robot's springs locked). ``actuated``: the actuated joints of a
    model that names none (an MJCF without ``<actuator>``). ``contacts``: bodies held
    to the world at their home placements (:mod:`loopdyn.mechanism.contacts`).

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
    if base is not None:
        spec = dataclasses.replace(spec, base=base)
    if lock:
        spec = dataclasses.replace(spec, locked=tuple(lock))
    if actuated:
        if spec.actuated:
            raise InputError(spec.source or spec.name, "--actuated", "the model names its "
                             f"actuated joints ({', '.join(spec.actuated)}): --actuated is "
                             "for a model that names none")
        spec = dataclasses.replace(spec, actuated=list(actuated), gear=None,
                                   effort_negative=None)
    if contacts:
        from .contacts import parse_contacts

        spec = dataclasses.replace(spec, contacts=parse_contacts(contacts)
                                   if isinstance(contacts, str) else tuple(contacts))
    return assemble_spec(spec)
