"""``load(ROBOT)``: a shipped name, a parametric ``.toml`` file or an assembly ``.json``."""

from __future__ import annotations

from pathlib import Path

from .description.assembly import load_assembly
from .description.parametric import load_parametric
from .description.schema import RobotDescription
from .description.shipped import SHIPPED, load_shipped
from .errors import InputError, did_you_mean
from .model.robot import ParallelRobot


def load_description(robot: str | Path) -> RobotDescription:
    """The description behind a ROBOT argument (no Pinocchio model built).

    Raises:
        InputError: Unknown name, missing or malformed file.
    """
    text = str(robot)
    if text in SHIPPED:
        return load_shipped(text)
    path = Path(text)
    if path.suffix.lower() == ".toml":
        return load_parametric(path)  # it refuses a missing or non-regular file by name
    if path.suffix.lower() == ".json":
        return load_assembly(path)
    if path.is_dir() and (path / "assembly.json").is_file():
        return load_assembly(path / "assembly.json")
    raise InputError(text, None, "not a shipped robot (" + ", ".join(SHIPPED)
                     + "), a parametric .toml file or an assembly .json file"
                     + did_you_mean(path.name, SHIPPED))



def load(robot: str | Path | RobotDescription) -> ParallelRobot:
    """Build the robot: parse, validate, model every leg, check the loops close at home.

    Raises:
        InputError: A malformed description or leg URDF (file and element named).
        AssemblyError: ``q_home`` does not close a loop at ``home``.
        ModelError: The home pose is singular.
    """
    from .kinematics.jacobians import check_home

    desc = robot if isinstance(robot, RobotDescription) else load_description(robot)
    general = next((leg for leg in desc.legs if leg.general), None)
    if general is not None:
        from .errors import ModelError

        raise ModelError(f"{desc.source}: leg {general.name} has "
                         + ("spherical joints" if general.spherical else
                            f"{len(general.q_home)} joints") + ": a robot with such legs is a "
                         "mechanism (loopdyn.mechanism.load; every loopdyn command takes it)")
    model = ParallelRobot(desc)
    check_home(model)
    return model


def is_mechanism(model: str | Path, task: str | None = None,
                 loops: str | Path | None = None) -> bool:
    """Whether MODEL goes to the general mechanism core: any model but a version-1 robot
    the Stewart engine takes, or any model given a task frame or loop closures."""
    return bool(task or loops) or model_kind(model, loops) != "robot"


def model_kind(model: str | Path, loops: str | Path | None = None) -> str:
    """What a MODEL argument is: ``mjcf``, ``urdf-loops`` (a URDF with loop closures),
    ``mechanism`` (a ``loopdyn-mechanism/1`` file) or ``robot`` (a version-1 ROBOT).
    Light: it reads at most the first bytes of a ``.json`` file's format."""
    path = Path(str(model))
    suffix = path.suffix.lower()
    if loops is not None or suffix == ".urdf":
        return "urdf-loops"
    if suffix == ".xml":
        return "mjcf"
    if path.is_dir() and (path / "assembly.json").is_file():  # an assembly's folder
        path, suffix = path / "assembly.json", ".json"
    if suffix == ".json" and path.is_file():
        from .documents import read_json

        try:
            data = read_json(path)
        except InputError:
            return "robot"  # the assembly reader names the problem
        if isinstance(data, dict) and data.get("format") == "loopdyn-mechanism/1":
            return "mechanism"
        legs = data.get("legs") if isinstance(data, dict) else None
        if isinstance(legs, list) and any(
                isinstance(leg, dict) and (leg.get("spherical") or (
                    isinstance(leg.get("q_home"), list) and len(leg["q_home"]) != 6))
                for leg in legs):
            return "stewart-legs"  # legs beyond the Stewart engines: a mechanism
    return "robot"
