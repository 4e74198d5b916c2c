"""A URDF with loop closures in the convention of Gepetto's example-parallel-robots: a
``robot.yaml`` beside ``robot.urdf`` (or any URDF with an explicit YAML file, the
command line's ``--loops FILE.yaml``) naming

- ``closed_loop``: pairs of frame names ``[A, B]`` held together, with ``type`` per pair:
  ``3d`` (the origins coincide: a point closure) or ``6d`` (the whole frames: a weld);
- ``name_mot``: the actuated joints (one-dof joints, in any order);
- ``joint_name`` / ``joint_type``: joints to rebuild once the URDF is read
  (``SPHERICAL``, ``CARDAN`` or ``UJOINT_XY``, ``FIXED``: see
  :mod:`loopdyn.mechanism.overrides`). Present but empty is accepted.

The tree is Pinocchio's URDF parse (root fixed to the world; meshes are never loaded,
so absent mesh files do not matter). A frame is the first one of that name, of any type
(a link, a joint or a fixed joint's frame), as ``Model.getFrameId``. Joint damping
(``<dynamics damping>``) is kept; friction (``<dynamics friction>``, onshape-to-robot's
``<joint_properties friction>``) is kept as the spec's ``friction``, which ``loopdyn
inverse`` reports as a term apart from the rigid-body efforts (those and ``simulate``
leave it out: the note says so).

The description's zero pose is not assembled (closure frames centimetres to a metre
apart, up to 180 degrees off). A least-norm Newton from it closes the loops but lands on
poor branches: it also turns joints that no loop contains (the residual is in world
axes, and turning the whole loop turns it), and on the digit- and talos-like legs it ends
within 0.01-0.06 rad of the gimbal lock of a ball joint made of three revolutes, where a
0.1 rad motor motion loses the branch. The start pose (``q_guess``) is therefore closed
here, from the zero pose, in stages: the actuated joints and every joint outside the
loops held at zero, first the closures' origins only (``point``), then the whole
closures. The branch is the one nearest the description's design pose: actuated joints
at zero, the passive joints of the loops moved. When that does not close, the holds are
released one by one (the actuated joints, then everything), then the same is tried from
the zero pose with the loops' passive joints turned by 0.05 rad (a zero pose can be
singular: Newton cannot leave a four-bar whose links lie in line). ``notes`` says which.
Digit-like: the rods to the foot still sit 6 degrees from their ball joints' gimbal lock
on this branch (the geometry puts them there): all six motors moved 0.2 rad in 20 samples,
or 0.3 rad in 80, lose the branch in those coordinates (0.15 rad in 20 does not).
"""

from __future__ import annotations

import difflib
import reprlib
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import InputError, LoopdynError
from ..fileutil import read_input_text
from ..spatial import Array
from . import kinematics as kin
from .files import tree_from_urdf
from .model import Closure, Mechanism, MechanismSpec, build

YAML_NAME = "robot.yaml"
KNOWN_KEYS = ("closed_loop", "type", "name_mot", "joint_name", "joint_type")
CLOSURE_KIND = {"3d": "point", "6d": "weld"}


def _nearest(word: str, choices: list[str], n: int = 3) -> str:
    """`` (nearest: 'a', 'b')`` naming up to ``n`` names close to ``word``."""
    near = difflib.get_close_matches(word, sorted(set(choices)), n=n, cutoff=0.5)
    return f" (nearest: {', '.join(repr(c) for c in near)})" if near else ""


def _one_line(text: str, limit: int = 200) -> str:
    return " ".join(str(text).split())[:limit]


def _shown(value: object) -> str:
    """A YAML value for a message, bounded (aliases can make a small file a huge tree)."""
    r = reprlib.Repr()
    r.maxlevel, r.maxlist, r.maxdict, r.maxstring, r.maxother = 3, 4, 4, 60, 60
    return _one_line(r.repr(value), 100)


def read_loops_yaml(path: Path) -> dict:
    """The YAML file's mapping, parsed safely (one-line InputError when malformed)."""
    import yaml

    text = read_input_text(path)
    try:
        data = yaml.safe_load(text)
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else None
        raise InputError(path, where, "malformed YAML: "
                         + _one_line(err.problem or err.context or "")) from None
    except (yaml.YAMLError, RecursionError, ValueError) as err:
        raise InputError(path, None, f"malformed YAML: {_one_line(str(err))}") from None
    if not isinstance(data, dict):
        raise InputError(path, None, "expected a mapping with closed_loop, type and name_mot, "
                         f"got {type(data).__name__}")
    return data


def _names(path: Path, key: str, value: object) -> list[str]:
    if not isinstance(value, list) or not all(isinstance(v, str) and v for v in value):
        raise InputError(path, key, f"expected a list of names, got {_shown(value)}")
    return list(value)


def _closures(path: Path, data: dict, notes: list[str]) -> list[Closure]:
    if "closed_loop" not in data:
        raise InputError(path, "closed_loop", "missing (the pairs of frames the loops hold "
                         "together)" + _did_you_mean_key(data, "closed_loop"))
    pairs = data["closed_loop"]
    if pairs is None:
        pairs = []
    if not isinstance(pairs, list):
        raise InputError(path, "closed_loop", "expected a list of [frame_A, frame_B] pairs")
    types = data.get("type")
    if types is None:
        types = ["6d"] * len(pairs)
        if pairs:
            notes.append(f"{path.name}: no 'type': every closure taken as 6d (a weld), the "
                         "convention's default")
    if not isinstance(types, list) or len(types) != len(pairs):
        raise InputError(path, "type", f"expected a list of {len(pairs)} entries (3d or 6d), "
                         "one per closed_loop pair")
    out = []
    for k, (pair, kind) in enumerate(zip(pairs, types)):
        where = f"closed_loop[{k}]"
        if not (isinstance(pair, list) and len(pair) == 2
                and all(isinstance(n, str) and n for n in pair)):
            raise InputError(path, where, "expected a pair of frame names [A, B], got "
                             + _shown(pair))
        name = kind.strip().lower() if isinstance(kind, str) else None
        if name not in CLOSURE_KIND:
            raise InputError(path, f"type[{k}]", f"{_shown(kind)} is not 3d or 6d")
        out.append(Closure(CLOSURE_KIND[name], pair[0], pair[1]))
    return out


def _did_you_mean_key(data: dict, key: str) -> str:
    near = difflib.get_close_matches(key, [str(k) for k in data], n=1)
    return f" (did you mean '{near[0]}'?)" if near else ""


def _overrides(path: Path, data: dict, model: pin.Model) -> pin.Model:
    """The model with the YAML's ``joint_name`` / ``joint_type`` joints rebuilt
    (:mod:`loopdyn.mechanism.overrides`); the model itself when there are none."""
    from .overrides import rebuild_joints

    names, types = data.get("joint_name"), data.get("joint_type")
    if names in (None, []) and types in (None, []):
        return model
    names = _names(path, "joint_name", names or [])
    types = _names(path, "joint_type", types or [])
    if len(names) != len(types):
        raise InputError(path, "joint_type", f"{len(types)} types for {len(names)} joint_name "
                         "entries")
    if len(set(names)) != len(names):
        raise InputError(path, "joint_name", "a joint is named twice")
    return rebuild_joints(model, dict(zip(names, types)), path)


def _check_names(path: Path, model: pin.Model, closures: list[Closure],
                 motors: list[str]) -> None:
    frames = [f.name for f in model.frames]
    for k, c in enumerate(closures):
        for name in (c.frame_a, c.frame_b):
            if not model.existFrame(name):
                raise InputError(path, f"closed_loop[{k}]", f"no frame or link named '{name}' "
                                 "in the URDF" + _nearest(name, frames))
    joints = [model.names[j] for j in range(1, model.njoints)]
    if not motors:
        raise InputError(path, "name_mot", "no actuated joint")
    for name in motors:
        if not model.existJointName(name):
            if model.existFrame(name):
                j = model.frames[model.getFrameId(name)].parentJoint
                raise InputError(path, "name_mot", f"'{name}' is a link or frame, not a joint"
                                 + (f" (it moves with the joint '{model.names[j]}')" if j
                                    else ""))
            raise InputError(path, "name_mot", f"'{name}' is not a joint of the URDF"
                             + _nearest(name, joints))


def _friction_notes(text: str, model: pin.Model) -> list[str]:
    """Joints with friction: Pinocchio's (``<dynamics friction>``) and the
    ``<joint_properties friction>`` of onshape-to-robot exports (which Pinocchio skips)."""
    found = {model.names[j]: float(model.friction[model.idx_vs[j]])
             for j in range(1, model.njoints)
             if model.nvs[j] and np.any(model.friction[model.idx_vs[j]:model.idx_vs[j]
                                                       + model.nvs[j]] != 0)}
    try:
        root = ET.fromstring(text)
    except ET.ParseError:
        root = None
    if root is not None:
        for joint in root.iter("joint"):
            for prop in joint.iter("joint_properties"):
                try:
                    value = float(prop.get("friction", "0"))
                except ValueError:
                    continue
                if value != 0 and joint.get("name") not in found:
                    found[str(joint.get("name"))] = value
    if not found:
        return []
    listed = ", ".join(f"{n} {v:g}" for n, v in list(found.items())[:4])
    more = f" and {len(found) - 4} more" if len(found) > 4 else ""
    return [f"joint friction is not modelled (Coulomb friction in the URDF: {listed}{more})"]


def _friction(path: Path, text: str, model: pin.Model) -> Array:
    """Coulomb friction per velocity: Pinocchio's (``<dynamics friction>``), and on a
    one-dof joint without it the ``<joint_properties friction>`` of onshape-to-robot
    exports (the same number; a negative or unreadable one is refused)."""
    friction = np.array(model.friction, dtype=float)
    try:
        root = ET.fromstring(text)
    except ET.ParseError:
        return friction
    for joint in root.iter("joint"):
        name = joint.get("name")
        for prop in joint.iter("joint_properties"):
            if prop.get("friction") is None or not name or not model.existJointName(name):
                continue
            try:
                value = float(prop.get("friction", "0"))
            except ValueError:
                value = np.nan
            if not (np.isfinite(value) and value >= 0):
                raise InputError(path, f"joint '{name}'", f"joint_properties friction "
                                 f"{prop.get('friction')!r}: expected a finite, "
                                 "non-negative number")
            j = model.getJointId(name)
            i = model.idx_vs[j]
            if model.nvs[j] == 1 and friction[i] == 0:
                friction[i] = value
    return friction


def _damping(path: Path, model: pin.Model) -> Array:
    damping = np.array(model.damping, dtype=float)
    for j in range(1, model.njoints):
        i, n = model.idx_vs[j], model.nvs[j]
        c = damping[i:i + n]
        if n and not (np.all(np.isfinite(c)) and np.all(c >= 0)):
            raise InputError(path, f"joint '{model.names[j]}'", f"damping {c.tolist()}: "
                             "expected a finite, non-negative value")
    return damping


# --- the start pose -------------------------------------------------------------------------
def _support(model: pin.Model, frame_id: int) -> set[int]:
    j, out = model.frames[frame_id].parentJoint, set()
    while j > 0:
        out.add(j)
        j = model.parents[j]
    return out


def loop_joints(mech: Mechanism) -> set[int]:
    """The joints some loop runs through: on one closure frame's path to the world and
    not the other's (a common ancestor carries the whole loop and closes none of it)."""
    out: set[int] = set()
    for fa, fb in mech.frame_ids:
        out |= _support(mech.model, fa) ^ _support(mech.model, fb)
    return out


def _holding(mech: Mechanism, held: list[int], kind: str | None) -> Mechanism:
    """``mech`` with the one-dof joints ``held`` as coordinates (and every closure made a
    ``kind`` closure, if given): a closure solve on it holds those joints."""
    model = mech.model
    closures = mech.closures if kind is None else [Closure(kind, c.frame_a, c.frame_b)
                                                   for c in mech.closures]
    return build(MechanismSpec(mech.name, model, list(closures),
                               [model.names[j] for j in held], source=mech.source))


def _closed(mech: Mechanism, s: kin.Scratch, q: Array) -> bool:
    r = kin.residual(mech, s, q)
    return bool(np.all(np.isfinite(q)) and (r.size == 0 or np.abs(r).max() < kin.CLOSE_TOL))


def staged_start(mech: Mechanism, q0: Array) -> tuple[Array | None, str]:
    """An assembled configuration near ``q0`` and how it was found (None when no stage
    closes the loops). Stages, each a damped least-norm Newton of the core: with joints
    held at their values in ``q0``, the closures' origins first, then the whole
    closures; the holds tried in turn: (1) the actuated joints and every joint outside
    the loops, (2) the joints outside the loops, (3) none. Then the same from ``q0`` with
    the loops' joints turned by a fixed 0.05 rad pattern (a zero pose may be singular,
    e.g. a four-bar's links in line, where Newton cannot move). The first assembly where
    the actuated joints fix the motion is taken; a singular one only when none is."""
    model = mech.model
    inside = loop_joints(mech)
    one_dof = [j for j in range(1, model.njoints) if model.nvs[j] == 1]
    outside = [j for j in one_dof if j not in inside]
    motors = [int(j) for j in mech.act_j]
    holds = [(sorted(set(outside) | set(motors)),
              "the actuated joints and the joints outside the loops held"),
             (outside, "the joints outside the loops held, the actuated joints moved"),
             ([], "nothing held")]
    nudge = np.zeros(model.nv)
    for k, j in enumerate(sorted(inside - set(motors))):
        i, n = model.idx_vs[j], model.nvs[j]
        nudge[i:i + n] = 0.05 * (1.0 if k % 2 == 0 else -1.0)
    s = kin.Scratch.of(mech)
    singular: tuple[Array, str] | None = None
    for start, moved in ((np.array(q0, dtype=float), ""),
                         (pin.integrate(model, np.asarray(q0, dtype=float), nudge),
                          ", the passive loop joints first turned by 0.05 rad")):
        for held, how in holds:
            q = _solve_staged(mech, s, start, held, motors)
            if q is None:
                continue
            if kin.shaping(mech, s, q).rank_UN == len(mech.actuated):
                return q, how + moved
            singular = singular or (q, how + moved + "; a singular configuration: the "
                                    "actuated joints do not fix the motion there")
    return singular if singular else (None, "no stage closed the loops")


def _solve_staged(mech: Mechanism, s: kin.Scratch, q: Array, held: list[int],
                  motors: list[int]) -> Array | None:
    """The closures' origins, then the whole closures, ``held`` joints kept."""
    try:
        pts = _holding(mech, held or motors, "point")
        u = kin.joint_values(pts, q) if held else None
        q, _, _ = kin.solve_positions(pts, kin.Scratch.of(pts), q, u, max_iter=200)
        full = _holding(mech, held, None) if held else mech
        q, _, _ = kin.solve_positions(full, kin.Scratch.of(full), q, u, max_iter=200)
    except LoopdynError:
        return None
    return q if _closed(mech, s, q) else None


def _largest_change(model: pin.Model, dq: Array) -> str:
    best, name = 0.0, ""
    for j in range(1, model.njoints):
        i, n = model.idx_vs[j], model.nvs[j]
        if n and float(np.abs(dq[i:i + n]).max()) > best:
            best, name = float(np.abs(dq[i:i + n]).max()), model.names[j]
    return f"{best:.3g} rad or m ({name})" if name else "0"


# --- the loader -------------------------------------------------------------------------
def load_urdf_loops(urdf_path: str | Path, yaml_path: str | Path | None = None
                    ) -> MechanismSpec:
    """The mechanism of a URDF and its loop closures (``robot.yaml`` beside it, or
    ``yaml_path``), its start pose assembled from the URDF zero pose (see the module).

    Raises:
        InputError: A file missing or malformed; a frame or joint the YAML names that
            the URDF lacks (the nearest names given), or a joint override of an unknown
            joint or kind.
    """
    urdf_path = Path(urdf_path)
    if yaml_path is None:
        yaml_path = urdf_path.parent / YAML_NAME
        if not yaml_path.exists() and not yaml_path.is_symlink():
            raise InputError(urdf_path, None, f"no {YAML_NAME} beside it: the loop closures "
                             "of a URDF come from a YAML file (give one with --loops "
                             "FILE.yaml)")
    yaml_path = Path(yaml_path)
    text = read_input_text(urdf_path)
    model = tree_from_urdf(text, urdf_path)
    data = read_loops_yaml(yaml_path)
    notes: list[str] = []
    closures = _closures(yaml_path, data, notes)
    if "name_mot" not in data:
        raise InputError(yaml_path, "name_mot", "missing (the actuated joints)"
                         + _did_you_mean_key(data, "name_mot"))
    motors = _names(yaml_path, "name_mot", data["name_mot"])
    model = _overrides(yaml_path, data, model)
    unused = [str(k) for k in data if k not in KNOWN_KEYS]
    if unused:
        notes.append(f"{yaml_path.name}: keys not used: {', '.join(sorted(unused))}")
    _check_names(yaml_path, model, closures, motors)
    name = urdf_path.parent.name if urdf_path.name == "robot.urdf" and urdf_path.parent.name \
        else urdf_path.stem
    model.name = name
    notes += _friction_notes(text, model)
    damping = _damping(urdf_path, model)
    zero = pin.neutral(model)
    spec = MechanismSpec(name, model, closures, motors, damping=damping, q_guess=zero,
                         source=str(urdf_path), notes=notes,
                         friction=_friction(urdf_path, text, model))
    mech = build(spec)
    q, how = staged_start(mech, zero)
    if q is None:
        notes.append("the loops did not close from the URDF zero pose in the loader's "
                     "stages; the start pose is the zero pose")
    else:
        dq = pin.difference(model, zero, q)
        if np.abs(dq).max() > 0:
            notes.append(f"start pose: the URDF zero pose with the loops closed ({how}; "
                         f"closure origins first, then the whole closures), largest change "
                         f"{_largest_change(model, dq)}")
        spec.q_guess = q
    return spec

