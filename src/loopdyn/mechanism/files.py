"""loopdyn's own mechanism file, format ``loopdyn-mechanism/1`` (docs/CONTRACT.md):
one URDF tree, the closures, the actuated joints, an optional task frame and a home.

The project adds one optional key, ``start``: the whole tree's configuration (joint
name -> its Pinocchio configuration values) from which the home's closure solve
starts, so that a file written by ``loopdyn assemble`` keeps the assembly branch.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..documents import read_json_document
from ..errors import InputError
from ..fileutil import read_input_text, write_atomic
from ..spatial import Array
from .model import CLOSURE_ROWS, Closure, Mechanism, MechanismSpec, Task

FORMAT = "loopdyn-mechanism/1"
KEYS = {"format", "name", "urdf", "gravity", "closures", "actuated", "task", "home", "start",
        "gear", "base"}


def _numbers(path: Path, where: str, value: Any, n: int | None = None) -> Array:
    try:
        a = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(path, where, f"expected numbers, got {value!r}") from None
    if (n is not None and a.shape != (n,)) or not np.all(np.isfinite(a)):
        raise InputError(path, where, f"expected {n or 'some'} finite numbers, got {value!r}")
    return a


def tree_from_urdf(text: str, source: object) -> pin.Model:
    """Pinocchio's tree of a URDF text, the root fixed to the world; the text checked by
    loopdyn first (well-formed, every link's inertial a body's:
    :func:`loopdyn.model.urdf_chain.link_inertials`), the parser's own lines on stderr
    kept out of the terminal (the one line of an error says what they said).

    Raises:
        InputError: The file and the element named.
    """
    from ..fileutil import captured_stderr
    from ..model.urdf_chain import _read_urdf, link_inertials

    _, _, robot = _read_urdf(text, str(source))
    link_inertials(robot, str(source))
    with captured_stderr() as said:
        try:
            return pin.buildModelFromXML(text)
        except (ValueError, RuntimeError) as err:
            failure = err
    import re

    parser = re.sub(r"\s*at line \d+ in \S+", "", "".join(said))  # (urdfdom's sources)
    words = " ".join((str(failure) + " " + parser).split())[:240]
    raise InputError(source, None, f"not a URDF Pinocchio can read: {words}") from None


def read_mechanism_file(path: str | Path) -> MechanismSpec:
    """The spec of a mechanism file (checked by :func:`loopdyn.mechanism.model.build`).

    Raises:
        InputError: The file or a key is malformed (file and key named).
    """
    path = Path(path)
    data = read_json_document(path, FORMAT)
    unknown = sorted(set(data) - KEYS)
    if unknown:
        raise InputError(path, unknown[0], f"unknown key (keys: {', '.join(sorted(KEYS))})")
    for key in ("urdf", "actuated"):
        if key not in data:
            raise InputError(path, key, "missing")
    if not isinstance(data["urdf"], str) or not data["urdf"] or "\0" in data["urdf"]:
        raise InputError(path, "urdf", "expected a file name")
    urdf = (path.parent / data["urdf"]).resolve()
    try:
        text = read_input_text(urdf)
    except InputError as err:  # the mechanism file names the file it cannot have
        raise InputError(path, "urdf", f"{err}") from None
    model = tree_from_urdf(text, urdf)
    model.name = str(data.get("name", path.stem))
    gravity = _numbers(path, "gravity", data.get("gravity", [0.0, 0.0, -9.81]), 3)
    model.gravity = pin.Motion(gravity, np.zeros(3))
    closures = []
    raw = data.get("closures", [])
    if not isinstance(raw, list):
        raise InputError(path, "closures", "expected a list")
    for k, c in enumerate(raw):
        where = f"closures[{k}]"
        if not isinstance(c, dict) or not isinstance(c.get("type"), str) or \
                c["type"] not in CLOSURE_ROWS or not all(
                isinstance(c.get(f), str) for f in ("frame_a", "frame_b")):
            raise InputError(path, where, 'expected {"type": point|weld|hinge, "frame_a": '
                             '..., "frame_b": ...[, "axis": [x, y, z]]}')
        axis = None
        if c["type"] == "hinge":
            axis = tuple(_numbers(path, f"{where}.axis", c.get("axis"), 3))
        closures.append(Closure(c["type"], c["frame_a"], c["frame_b"], axis))
    actuated = data["actuated"]
    if not isinstance(actuated, list) or not all(isinstance(a, str) for a in actuated):
        raise InputError(path, "actuated", "expected a list of joint names")
    task = None
    if "task" in data:
        t = data["task"]
        if not isinstance(t, dict) or not isinstance(t.get("frame"), str) or \
                not isinstance(t.get("mask", "xyzrpy"), str):
            raise InputError(path, "task", 'expected {"frame": name[, "mask": "xyz"]}')
        task = Task(t["frame"], t.get("mask", "xyzrpy"))
    home, home_pose = None, None
    if "home" in data:
        h = data["home"]
        if not isinstance(h, dict):
            raise InputError(path, "home", "expected an object")
        if set(h) <= {"xyz", "rpy"} and "xyz" in h:
            home_pose = np.concatenate([_numbers(path, "home.xyz", h["xyz"], 3),
                                        _numbers(path, "home.rpy", h.get("rpy", [0, 0, 0]), 3)])
        else:
            home = {k: float(_numbers(path, f"home.{k}", v, 1)[0]) for k, v in h.items()}
    q_guess = pin.neutral(model)
    if "start" in data:
        start = data["start"]
        if not isinstance(start, dict):
            raise InputError(path, "start", "expected joint name -> configuration values")
        for name, values in start.items():
            if not model.existJointName(name):
                raise InputError(path, f"start.{name}", "no such joint")
            j = model.getJointId(name)
            i, n = model.idx_qs[j], model.nqs[j]
            q_guess[i:i + n] = _numbers(path, f"start.{name}", values, n)
    gear = data.get("gear")
    base = data.get("base", "free")
    if base not in ("free", "fixed"):
        raise InputError(path, "base", f"expected \"free\" or \"fixed\" (welded to the world at "
                         f"its home pose), got {base!r}")
    return MechanismSpec(model.name, model, closures, list(actuated), task=task,
                         gear=None if gear is None else list(_numbers(path, "gear", gear)),
                         q_guess=q_guess, home=home, home_pose=home_pose,
                         damping=np.array(model.damping), source=str(path), base=base)


def mechanism_json(mech: Mechanism, urdf_name: str, q_home: Array) -> dict[str, Any]:
    """The mechanism file of ``mech`` with its home at ``q_home`` (assembled): the
    actuated joints' values as ``home`` and the whole configuration as ``start``."""
    from .kinematics import joint_values

    model = mech.model
    start = {}
    for j in range(1, model.njoints):
        i, n = model.idx_qs[j], model.nqs[j]
        start[model.names[j]] = [float(x) for x in q_home[i:i + n]]
    home = {name: float(x) for name, x in zip(mech.actuated, joint_values(mech, q_home))}
    doc: dict[str, Any] = {
        "format": FORMAT,
        "name": mech.name,
        "urdf": urdf_name,
        "gravity": [float(x) for x in model.gravity.linear],
        "closures": [{"type": c.kind, "frame_a": c.frame_a, "frame_b": c.frame_b}
                     | ({"axis": list(c.axis)} if c.axis is not None else {})
                     for c in mech.closures],
        "actuated": list(mech.actuated),
    }
    if not np.all(mech.gear == 1.0):
        doc["gear"] = [float(g) for g in mech.gear]
    if mech.task is not None:
        doc["task"] = {"frame": mech.task.frame, "mask": mech.task.mask}
    doc["home"] = home
    doc["start"] = start
    return doc


def write_mechanism_file(path: str | Path, doc: dict[str, Any]) -> None:
    write_atomic(path, json.dumps(doc, indent=2) + "\n")
