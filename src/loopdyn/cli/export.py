"""``loopdyn export MODEL -o DIR``: a version-1 robot's assembly file and leg URDFs, or
(``--format mjcf``) any model as MJCF for MuJoCo.
"""

from __future__ import annotations

import argparse
import contextlib
from pathlib import Path

from ..defaults import SHIPPED
from ..errors import InputError
from ..fileutil import write_together
from .models import MODEL_HELP, add_model_options, load_model
from .util import check_output, check_output_folder, late, say


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``export`` to the subparsers ``sub``."""
    robot_help = (f"a shipped robot ({', '.join(SHIPPED)}), a parametric .toml file or an "
                  "assembly .json file")
    exp = sub.add_parser("export", help="write the assembly file and leg URDFs, or "
                         "(--format mjcf) any model as MJCF for MuJoCo")
    exp.add_argument("robot", metavar="MODEL", help=f"{robot_help}; with --format mjcf "
                     f"any MODEL: {MODEL_HELP}")
    exp.add_argument("-o", "--output", required=True, metavar="DIR", help="the folder to "
                     "write (made if missing; the folder that holds it must exist)")
    exp.add_argument("--format", choices=("assembly", "mjcf"), default="assembly",
                     help="assembly (default): DIR/assembly.json and DIR/legs/*.urdf; mjcf: "
                     "DIR/<name>.xml, closures as equalities, the actuated joints as "
                     "motors, at the assembled home (keyframe 'home')")
    add_model_options(exp)
    exp.add_argument("--quiet", action="store_true", help="no closing line on stderr")
    exp.set_defaults(func=late(__name__, 'run'))


def run(args: argparse.Namespace) -> int:
    if getattr(args, "format", "assembly") == "mjcf":  # any MODEL, as MJCF for MuJoCo
        return export_mjcf(args)
    for option in ("task", "loops"):
        if getattr(args, option, None):
            raise InputError(None, f"--{option}", "applies to --format mjcf only (the "
                             "assembly format exports a version-1 ROBOT)")
    from ..description.assembly import leg_file_names, write_assembly
    from ..loading import load

    out = Path(args.output)
    check_output_folder(out)
    robot = load(args.robot)  # validates everything before anything is written
    files = [args.robot] + robot.description.files()
    targets = [out / "assembly.json"] + [out / "legs" / n for n in leg_file_names(
        robot.description)]
    for target in targets:
        if target.exists():
            check_output(target, files)  # not the input assembly or one of its URDFs
    made = [d for d in (out, out / "legs") if not d.exists()]
    try:
        with write_together():  # the assembly and its URDFs, or none of them
            path = write_assembly(robot.description, out)
    except BaseException:
        for folder in reversed(made):  # and no folder of its own left behind
            with contextlib.suppress(OSError):
                folder.rmdir()
        raise
    say(args, f"wrote {path} and {len(robot.legs)} leg URDFs in {path.parent / 'legs'}")
    return 0


def export_mjcf(args: argparse.Namespace) -> int:
    """``loopdyn export MODEL --format mjcf -o DIR``: ``DIR/<name>.xml``, any MODEL at its
    assembled home, checked in MuJoCo (it compiles, its closures hold at home) before it
    is written; nothing is left behind on an error (DIR included, when this made it)."""
    import contextlib

    from ..fileutil import write_together
    from ..mechanism.mjcf_out import file_name, mjcf_model, write_export

    out = Path(args.output)
    check_output_folder(out)
    asm = load_model(args)  # validates everything before anything is written
    mech = asm.mech
    export = mjcf_model(mech, asm.q_home)  # refuses what MJCF cannot hold, named
    target = out / file_name(mech)
    if target.exists():
        check_output(target, [args.robot, getattr(args, "loops", None), mech.source])
    made = not out.exists()
    if made:
        out.mkdir()
    try:
        with write_together():
            path = write_export(export, mech, out)
    except BaseException:
        if made:
            with contextlib.suppress(OSError):
                out.rmdir()
        raise
    left = f"; {len(export.notes)} note(s) in the file" if export.notes else ""
    say(args, f"wrote {path} ({export.nv} degrees of freedom in MuJoCo, "
        f"{len(mech.closures)} closure(s) as equalities, {len(mech.actuated)} motor(s), "
        f"keyframe 'home'; compiled and closed at home in MuJoCo{left})")
    return 0


def urdf_of(spec, model: str) -> str:
    """The URDF file a mechanism file or a URDF with loops is built on."""
    p = Path(str(model))
    if p.suffix.lower() == ".urdf":
        return str(p)
    from ..documents import read_json

    data = read_json(p)
    return str((p.parent / data["urdf"]))
