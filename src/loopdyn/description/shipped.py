"""The shipped example robots, loadable by name."""

from __future__ import annotations

from importlib import resources

from ..defaults import SHIPPED  # noqa: F401  (re-exported)
from .parametric import load_parametric
from .schema import RobotDescription


def shipped_text(name: str) -> str:
    """The parametric file of a shipped robot."""
    return resources.files("loopdyn").joinpath("robots", f"{name}.toml").read_text("utf-8")


def load_shipped(name: str) -> RobotDescription:
    return load_parametric(f"{name}.toml", text=shipped_text(name))
