"""``loopdyn assemble MODEL -o FILE.json``: close a mechanism's loops at its home and
write a mechanism file assembled exactly.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import InputError
from .export import urdf_of
from .models import add_model_options, load_model
from .util import check_output, late, say


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``assemble``."""
    asm = sub.add_parser("assemble", help="close a mechanism's loops at its home and "
                         "write a mechanism file assembled exactly")
    asm.add_argument("robot", metavar="MODEL", help="a mechanism file or a URDF with loop "
                     "closures")
    asm.add_argument("-o", "--output", required=True, metavar="FILE.json")
    add_model_options(asm)
    asm.add_argument("--quiet", action="store_true", help="no lines on stderr but errors")
    asm.set_defaults(func=late(__name__, 'run'))


def run(args: argparse.Namespace) -> int:
    """``loopdyn assemble MODEL -o FILE``: close the loops from the file's home or start
    pose, print the correction per joint, write a mechanism file assembled exactly."""
    import numpy as np

    from ..fileutil import write_together
    from ..loading import model_kind
    from ..mechanism.files import mechanism_json, write_mechanism_file
    from ..mechanism.loading import mechanism_spec

    out = Path(args.output)
    check_output(out, [args.robot, getattr(args, "loops", None)])
    kind = model_kind(args.robot, getattr(args, "loops", None))
    if kind not in ("mechanism", "urdf-loops"):
        raise InputError(args.robot, None, "assemble writes a mechanism file, whose tree is "
                         "a URDF: give a mechanism file or a URDF with loop closures")
    asm = load_model(args)
    mech = asm.mech
    spec = mechanism_spec(args.robot, loops=getattr(args, "loops", None))
    urdf = urdf_of(spec, args.robot)
    import pinocchio as pin

    model = mech.model
    # the correction from the description's own pose: a URDF's zero pose (its loader may
    # have begun the closure solve for us), a mechanism file's start
    start = pin.neutral(model) if kind == "urdf-loops" else spec.q_guess
    correction = pin.difference(model, start, asm.q_home)
    say(args, f"closed {len(mech.closures)} loop(s); the correction per joint from the "
        f"{'zero pose' if kind == 'urdf-loops' else 'start pose'} [rad or m]:")
    for j in range(1, model.njoints):
        i, n = model.idx_vs[j], model.nvs[j]
        c = correction[i:i + n]
        if n and np.abs(c).max() > 1e-12:
            say(args, f"  {model.names[j]}: {np.round(c, 9).tolist()}")
    doc = mechanism_json(mech, str(Path(urdf).resolve()), asm.q_home)
    with write_together():
        write_mechanism_file(out, doc)
    say(args, f"wrote {out} (every loop closed to 1e-12; largest correction "
        f"{np.abs(correction).max():.3g} rad or m)")
    return 0
