"""MODEL arguments for every command: the kinds of model (a version-1 robot the Stewart
engine takes, or a mechanism), the options that say which (``--task``, ``--loops``), the
mechanism's loading and its shared options (``--weights``, ``--gear``, ``--report``).
Nothing heavy is imported until a command runs.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import InputError
from .util import check_output, say

RATING_HELP = ("NAME=EFFORT[:VELOCITY],...: the actuators' ratings, joint side [N or N m; "
               "m/s or rad/s] (NAME an efforts column or its actuated joint), in place of "
               "the model's (URDF <limit effort velocity>, MJCF forcerange)")


MODEL_HELP = ("an MJCF file (.xml), a URDF with loop closures (robot.yaml beside it, or "
              "--loops), a mechanism file (.json), or a shipped robot, .toml or assembly")


def add_model_options(p: argparse.ArgumentParser) -> None:
    """``--task`` and ``--loops``, for every command that takes a MODEL."""
    p.add_argument("--task", metavar="FRAME[:MASK]", help="the task frame (a link, frame, "
                   "MJCF body or site) and its mask (xyz, xy, xyzrpy, ...): the trajectory "
                   "gives its pose")
    p.add_argument("--loops", metavar="FILE.yaml", help="the loop closures of a URDF, in "
                   "the convention of example-parallel-robots (default: robot.yaml beside "
                   "the URDF)")
    p.add_argument("--fix-base", action="store_true", help="weld a floating base (a free "
                   "joint from the world that nothing holds: a legged robot as published) "
                   "to the world at its home pose (MJCF keyframe home); without it such a "
                   "model is refused")
    p.add_argument("--lock", metavar="JOINT,...", help="hold these joints at their home "
                   "values (a rigid model of a compliant robot: its springs locked)")
    p.add_argument("--actuated", metavar="JOINT,...", help="the actuated joints of a model "
                   "that names none (an MJCF without <actuator>)")
    p.add_argument("--contacts", metavar="NAME[:point|:weld|:hinge:AXIS],...",
                   help="bodies, sites or frames held to the world at their home "
                   "placements (weld by default; hinge: turning about AXIS, x, y, z or "
                   "a:b:c, world axes); their wrenches are written as <name>.fx ... .mz")


def load_model(args: argparse.Namespace):
    """MODEL (with ``--task``, ``--loops``) as the one model type, an ``Assembled``
    (:func:`loopdyn.load`): a version-1 robot given neither is a ``ParallelRobot``,
    whose legs the Stewart engine solves in closed form."""
    from ..api import load

    return load(args.robot, loops=getattr(args, "loops", None),
                task=getattr(args, "task", None) or None,
                base="fixed" if getattr(args, "fix_base", False) else None,
                lock=_names(getattr(args, "lock", None), "--lock"),
                actuated=_names(getattr(args, "actuated", None), "--actuated"),
                contacts=getattr(args, "contacts", None))


def _names(text: str | None, option: str) -> tuple[str, ...]:
    """The joint names of ``--lock`` or ``--actuated``."""
    if text is None:
        return ()
    names = tuple(n.strip() for n in text.split(","))
    if not all(names):
        raise InputError(None, option, f"expected JOINT,..., got {text!r}")
    return names


def closed_form(model) -> bool:
    """Whether the Stewart engine takes the model (its legs have closed forms and it
    is given as a platform: no task frame or loops asked); else the mechanism core."""
    from ..model.robot import ParallelRobot

    return isinstance(model, ParallelRobot)


def say_if_compiling_mechanism(args: argparse.Namespace, mech, samples: int) -> None:
    """Say on stderr that the compiled mechanism engine is about to be compiled (a first
    run after installing that the kernels built at install do not serve: some 40 s
    here), unless ``--quiet``."""
    if getattr(args, "quiet", False):
        return
    from ..dynamics import compiled
    from ..mechanism.fast import can_run_fast, kernels

    if not can_run_fast(mech) or not compiled.is_jit(kernels(samples).chain):
        return
    from ..dynamics.kernels import not_cached
    from ..mechanism import tree_kernels

    if not_cached([tree_kernels.chain, tree_kernels.efforts]):
        say(args, "compiling the mechanism kernels (first run after installing, about a "
            "minute; the next runs load them from the cache)")


def weights_of(text: str | None, actuated: tuple[str, ...]):
    """``--weights name=w,...``: one weight per actuated joint (1 where not named)."""
    return named_values(text, actuated, "--weights", default=1.0,
                        noun="an actuated joint", expected="name=weight",
                        positive="a weight is positive and finite")


def named_values(text: str | None, names, option: str, *, default: float, noun: str,
                 expected: str, positive: str):
    """``NAME=VALUE,...``: one positive, finite value per name of ``names`` (``default``
    where not named); None without the option.

    Raises:
        InputError: A name not among ``names`` (``noun`` says what they are), a name
            given twice, a part not ``expected``, a value not positive and finite
            (``positive`` says so).
    """
    if text is None:
        return None
    import numpy as np

    from ..errors import did_you_mean

    names = tuple(names)
    out = np.full(len(names), float(default))
    seen: set[str] = set()
    for part in text.split(","):
        name, _, value = part.partition("=")
        name = name.strip()
        if name not in names:
            raise InputError(None, option, f"'{name}' is not {noun}"
                             + did_you_mean(name, names))
        if name in seen:
            raise InputError(None, option, f"'{name}' is given twice")
        seen.add(name)
        try:
            x = float(value)
        except ValueError:
            raise InputError(None, option, f"{part!r}: expected {expected}") from None
        if not (np.isfinite(x) and x > 0):
            raise InputError(None, option, f"{part!r}: {positive}")
        out[names.index(name)] = x
    return out


def samples_of(path: str, mech):
    """The trajectory's independent coordinates for ``mech``: (mechanism to use, samples
    with derivatives) (:func:`loopdyn.mechanism.trajectory.read_coordinates`)."""
    from ..mechanism.trajectory import read_coordinates

    return read_coordinates(path, mech)


def report_target(args: argparse.Namespace, inputs: list) -> Path | None:
    """The ``--report`` file of ``args``, checked before the run (None without it): not
    an input, not the efforts file or the figure, in an existing folder.

    Raises:
        InputError: A missing folder, a folder, an input, the same file as another output.
    """
    name = getattr(args, "report", None)
    if name is None:
        return None
    if str(name) == "-" and str(args.output) == "-":
        raise InputError(None, "--report", "the efforts go to stdout (-o -): write the "
                         "report to a file")
    check_output(name, inputs)
    path = Path(name)
    if str(name) != "-":
        for option, other in (("-o", args.output), ("--plot", getattr(args, "plot", None))):
            if other is not None and str(other) != "-" and \
                    Path(other).resolve() == path.resolve():
                raise InputError(path, None, f"--report names the same file as {option}")
    return path


def gear_option(text: str | None, names: list[str], joints: list[str]):
    """``--gear``: one ratio for every actuator, or ``NAME=RATIO,...`` (NAME an efforts
    column such as ``f3`` or the actuated joint's name; the others keep theirs); None
    without the option.

    Raises:
        InputError: Not a number, zero or not finite, an unknown name.
    """
    if text is None:
        return None
    import math

    import numpy as np

    from ..defaults import MAX_GEAR
    from ..limits import actuator_index

    def ratio(part: str) -> float:
        try:
            value = float(part)
        except ValueError:
            raise InputError(None, "--gear", f"{part!r}: expected a ratio or "
                             "NAME=RATIO,...") from None
        if not math.isfinite(value) or value == 0.0:
            raise InputError(None, "--gear", f"{part!r}: a ratio is finite and non-zero")
        if not 1.0 / MAX_GEAR <= abs(value) <= MAX_GEAR:
            raise InputError(None, "--gear", f"{part!r}: a drive's ratio is from "
                             f"{1.0 / MAX_GEAR:g} to {MAX_GEAR:g} in size")
        return value

    if "=" not in text:
        return np.full(len(names), ratio(text.strip()))
    out = np.full(len(names), np.nan)
    for part in text.split(","):
        name, _, value = part.partition("=")
        k = actuator_index(name.strip(), names, joints, "--gear")
        if not np.isnan(out[k]):
            raise InputError(None, "--gear", f"'{name.strip()}' is given twice")
        out[k] = ratio(value.strip())
    return out  # NaN: that actuator's own ratio


def unit_of(mech, j: int) -> str:
    return "N" if "P" in mech.model.joints[int(j)].shortname().replace("Spherical", "") \
        else "N m"
