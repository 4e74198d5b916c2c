"""Read and write assembly files, format ``loopdyn-assembly/1`` (see the contract)."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from ..documents import read_json_document
from ..errors import InputError
from ..fileutil import read_input_text
from ..spatial import Pose, rotation_from_rpy
from .schema import LegDescription, PlatformInertia, RobotDescription

FORMAT = "loopdyn-assembly/1"
_TOP = {"format", "name", "gravity", "platform", "home", "legs"}
_LEG = {"name", "urdf", "base", "end_frame", "end_in_platform", "actuated_joint", "q_home",
        "spherical"}
_OPTIONAL = {"name", "spherical"}


def _vec(path: Path, where: str, value: Any, shape: tuple[int, ...]) -> np.ndarray:
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(path, where, f"expected numbers of shape {shape}, got {value!r}") from None
    if a.shape != shape or not np.all(np.isfinite(a)):
        raise InputError(path, where, f"expected finite numbers of shape {shape}, got {value!r}")
    if np.abs(a).max(initial=0.0) > 1e6:
        raise InputError(path, where, "implausibly large values (limit 1e6 in SI units)")
    return a


def _pose(path: Path, where: str, value: Any) -> Pose:
    if not isinstance(value, dict) or set(value) - {"xyz", "rpy"} or "xyz" not in value:
        raise InputError(path, where, 'expected {"xyz": [x, y, z], "rpy": [r, p, y]}')
    xyz = _vec(path, f"{where}.xyz", value["xyz"], (3,))
    rpy = _vec(path, f"{where}.rpy", value.get("rpy", [0, 0, 0]), (3,))
    return Pose(xyz, rotation_from_rpy(rpy))


def _q_home(path: Path, where: str, value: Any) -> np.ndarray:
    """A leg's joint values at home: six for a Stewart leg, any number (at least one)
    for a leg that loads as a mechanism."""
    n = len(value) if isinstance(value, list) else 0
    if n < 1:
        raise InputError(path, where, "expected a list of joint values, one per joint of "
                         "the leg's chain")
    return _vec(path, where, value, (n,))


def _spherical(path: Path, where: str, value: Any) -> tuple[tuple[str, str, str], ...]:
    """``spherical``: groups of three joint names, each made one spherical joint."""
    if not isinstance(value, list) or not all(
            isinstance(g, list) and len(g) == 3 and all(isinstance(n, str) and n for n in g)
            for g in value):
        raise InputError(path, where, "expected a list of groups of three joint names, e.g. "
                         '[["ball_x", "ball_y", "ball_z"]]')
    names = [n for g in value for n in g]
    if len(set(names)) != len(names):
        raise InputError(path, where, "a joint is in two groups")
    return tuple(tuple(g) for g in value)


def _require(path: Path, where: str, obj: dict, keys: set[str]) -> None:
    missing = sorted(k for k in keys if k not in obj)
    if missing:
        raise InputError(path, where, f"missing key(s) {', '.join(missing)}")


def load_assembly(path: str | Path) -> RobotDescription:
    """Read an assembly file and the leg URDFs it names (validated later, on model build).

    Raises:
        InputError: Unreadable or malformed JSON, a wrong format tag, a missing or
            malformed key, a missing URDF (the file and key are named).
    """
    path = Path(path)
    data = read_json_document(path, FORMAT)
    _require(path, "(top level)", data, {"platform", "home", "legs"})
    plat = data["platform"]
    if not isinstance(plat, dict):
        raise InputError(path, "platform", "expected an object")
    _require(path, "platform", plat, {"mass", "inertia"})
    mass = float(_vec(path, "platform.mass", plat["mass"], ()))
    if mass <= 0.0:
        raise InputError(path, "platform.mass", f"must be positive, got {mass}")
    com = _vec(path, "platform.com", plat.get("com", [0, 0, 0]), (3,))
    inertia = _vec(path, "platform.inertia", plat["inertia"], (3, 3))
    ev = np.linalg.eigvalsh(0.5 * (inertia + inertia.T))
    if np.abs(inertia - inertia.T).max() > 1e-9 * np.abs(inertia).max() or ev.min() <= 0.0:
        raise InputError(path, "platform.inertia", "must be symmetric positive definite")
    gravity = _vec(path, "gravity", data.get("gravity", [0.0, 0.0, -9.81]), (3,))
    home = _pose(path, "home", data["home"])
    legs_raw = data["legs"]
    if not isinstance(legs_raw, list) or len(legs_raw) != 6:
        n = len(legs_raw) if isinstance(legs_raw, list) else "no"
        raise InputError(path, "legs", f"expected a list of six legs, got {n}")
    legs = []
    folder = path.parent
    for i, raw in enumerate(legs_raw):
        where = f"legs[{i}]"
        if not isinstance(raw, dict):
            raise InputError(path, where, "expected an object")
        _require(path, where, raw, _LEG - _OPTIONAL)
        unknown = sorted(set(raw) - _LEG)
        if unknown:
            raise InputError(path, where, f"unknown key(s) {', '.join(unknown)}")
        for key in ("urdf", "end_frame", "actuated_joint"):
            if not isinstance(raw[key], str) or not raw[key]:
                raise InputError(path, f"{where}.{key}", "expected a non-empty string")
        if "\0" in raw["urdf"]:
            raise InputError(path, f"{where}.urdf", "a file name cannot hold a NUL character")
        urdf_path = (folder / raw["urdf"]).resolve()
        if Path(raw["urdf"]).is_absolute() or not urdf_path.is_relative_to(folder.resolve()):
            raise InputError(path, f"{where}.urdf", f"'{raw['urdf']}' is outside the "
                             "assembly's folder (leg URDF paths are relative to it, inside it)")
        try:
            text = read_input_text(urdf_path)
        except InputError as err:
            raise InputError(path, f"{where}.urdf", f"{raw['urdf']}: {err.reason}") from None
        legs.append(
            LegDescription(
                name=str(raw.get("name", f"leg{i + 1}")),
                urdf_text=text,
                urdf_name=raw["urdf"],
                base=_pose(path, f"{where}.base", raw["base"]),
                end_frame=raw["end_frame"],
                end_in_platform=_pose(path, f"{where}.end_in_platform", raw["end_in_platform"]),
                actuated_joint=raw["actuated_joint"],
                q_home=_q_home(path, f"{where}.q_home", raw["q_home"]),
                urdf_path=urdf_path,
                spherical=_spherical(path, f"{where}.spherical", raw.get("spherical", [])),
            )
        )
    return RobotDescription(
        name=str(data.get("name", path.stem)),
        gravity=gravity,
        platform=PlatformInertia(mass, com, inertia),
        home=home,
        legs=tuple(legs),
        source=str(path),
    )


def _pose_json(pose: Pose) -> dict[str, list[float]]:
    return {"xyz": [float(v) for v in pose.p], "rpy": [float(v) for v in pose.rpy]}


def assembly_json(desc: RobotDescription, urdf_dir: str = "legs") -> dict[str, Any]:
    """The assembly document for ``desc``; leg URDFs are referenced under ``urdf_dir``."""
    return {
        "format": FORMAT,
        "name": desc.name,
        "gravity": [float(v) for v in desc.gravity],
        "platform": {
            "mass": float(desc.platform.mass),
            "com": [float(v) for v in desc.platform.com],
            "inertia": [[float(v) for v in row] for row in desc.platform.inertia],
        },
        "home": _pose_json(desc.home),
        "legs": [
            {
                "name": leg.name,
                "urdf": f"{urdf_dir}/{_leg_file(desc, k)}",
                "base": _pose_json(leg.base),
                "end_frame": leg.end_frame,
                "end_in_platform": _pose_json(leg.end_in_platform),
                "actuated_joint": leg.actuated_joint,
                "q_home": [float(v) for v in leg.q_home],
                **({"spherical": [list(g) for g in leg.spherical]} if leg.spherical else {}),
            }
            for k, leg in enumerate(desc.legs)
        ],
    }


def _leg_file(desc: RobotDescription, k: int) -> str:
    """A distinct file name for leg k (the source names may clash or hold folders)."""
    stem = Path(desc.legs[k].urdf_name).stem or f"leg{k + 1}"
    names = [Path(leg.urdf_name).stem for leg in desc.legs]
    return f"{stem}.urdf" if names.count(stem) == 1 else f"leg{k + 1}_{stem}.urdf"


def leg_file_names(desc: RobotDescription) -> list[str]:
    """The names :func:`write_assembly` gives the leg URDFs in ``legs/``."""
    return [_leg_file(desc, k) for k in range(len(desc.legs))]


def write_assembly(desc: RobotDescription, folder: str | Path) -> Path:
    """Write ``folder/assembly.json`` and ``folder/legs/*.urdf``; returns the assembly path.

    Files are written to temporary names and renamed, so a failure leaves no partial file.
    """
    folder = Path(folder)
    legs_dir = folder / "legs"
    try:
        legs_dir.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise InputError(folder, None, f"cannot create the output folder: {err}") from None
    from ..fileutil import write_atomic

    for name, leg in zip(leg_file_names(desc), desc.legs):
        write_atomic(legs_dir / name, leg.urdf_text)
    text = json.dumps(assembly_json(desc), indent=2) + "\n"
    target = folder / "assembly.json"
    write_atomic(target, text)
    return target


def is_assembly_path(path: str | os.PathLike[str]) -> bool:
    return str(path).lower().endswith(".json")
