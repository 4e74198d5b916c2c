"""The shipped example robots, loadable by name."""

from __future__ import annotations

from importlib import resources

from .parametric import load_parametric
from .schema import RobotDescription

SHIPPED = ("flight-simulator", "seed-sru", "servo-rus")


def shipped_text(name: str) -> str:
    """The parametric file of a shipped robot."""
    return resources.files("loopdyn").joinpath("robots", f"{name}.toml").read_text("utf-8")


def load_shipped(name: str) -> RobotDescription:
    return load_parametric(f"{name}.toml", text=shipped_text(name))
