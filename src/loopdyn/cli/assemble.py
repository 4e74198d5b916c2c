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
                         "write a mechanism file assembled exactly (an MJCF: the same MJCF "
                         "with a keyframe home that closes them)")
    asm.add_argument("robot", metavar="MODEL", help="a mechanism file, a URDF with loop "
                     "closures or an MJCF file")
    asm.add_argument("-o", "--output", required=True, metavar="FILE.json|FILE.xml")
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
    if kind == "mjcf":
        return _assemble_mjcf(args, out)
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


def _assemble_mjcf(args: argparse.Namespace, out: Path) -> int:
    """An MJCF file: the same file (comments, includes and all) with its keyframe
    ``home`` (made or replaced) at the configuration that closes its loops: the
    actuated joints at the file's home values, the rest solved from its start pose. A
    floating base does not matter here (nothing is computed but the closure). The file
    written is compiled by MuJoCo and read back, its loops closed at the keyframe to
    1e-12, before it replaces anything."""
    import os
    import tempfile
    import xml.etree.ElementTree as ET

    import mujoco
    import numpy as np
    import pinocchio as pin

    from ..fileutil import remove_if_there, write_atomic, write_together
    from ..mechanism import kinematics as kin
    from ..mechanism.assembly import _closed
    from ..mechanism.loading import mechanism_spec
    from ..mechanism.mjcf_compiled import qpos_from_q
    from ..mechanism.model import build

    for option in ("fix_base", "lock", "actuated", "contacts"):
        if getattr(args, option, None):
            raise InputError(None, "--" + option.replace("_", "-"), "assemble writes the "
                             "MJCF's own keyframe: give the model as the file has it")
    src = Path(args.robot)
    if out.suffix.lower() != ".xml":
        raise InputError(None, "-o", f"{out}: an MJCF is assembled into an MJCF (.xml)")
    parser = ET.XMLParser(target=ET.TreeBuilder(insert_comments=True))
    try:
        tree = ET.parse(src, parser)
    except ET.ParseError as err:
        raise InputError(src, None, f"not XML: {err}") from None
    root = tree.getroot()
    if out.resolve().parent != src.resolve().parent and any(
            "file" in e.attrib or e.tag == "compiler" and {"meshdir", "texturedir",
                                                          "assetdir"} & set(e.attrib)
            for e in root.iter()):
        raise InputError(None, "-o", f"{out}: the model names files by paths relative to "
                         f"its folder: write the assembled MJCF beside it, in {src.parent}")
    spec = mechanism_spec(src)
    mech = build(spec)
    s = kin.Scratch.of(mech)
    q, _ = _closed(spec, mech, s)
    m = mujoco.MjModel.from_xml_path(str(src))
    qpos = qpos_from_q(m, q)
    keyframe = root.find("keyframe")
    if keyframe is None:
        keyframe = ET.SubElement(root, "keyframe")
    key = next((k for k in keyframe.findall("key") if k.get("name") == "home"), None)
    if key is None:
        key = ET.SubElement(keyframe, "key", {"name": "home"})
    key.set("qpos", " ".join(f"{x:.17g}" for x in qpos))
    text = ET.tostring(root, encoding="unicode") + "\n"
    correction = float(np.abs(pin.difference(mech.model, spec.q_guess, q)).max(initial=0))
    # read back before writing (beside the output, so that its relative paths resolve)
    fd, tmp = tempfile.mkstemp(suffix=".xml", dir=out.resolve().parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        check = build(mechanism_spec(Path(tmp)))
        r = float(np.abs(kin.residual(check, kin.Scratch.of(check),
                                      check.q_guess)).max(initial=0))
    finally:
        remove_if_there(tmp)
    if not r < 1e-12:
        raise InputError(out, "keyframe 'home'", f"the written keyframe leaves the loops "
                         f"open by {r:.3g} (a defect of loopdyn)")
    with write_together():
        write_atomic(out, text)
    say(args, f"wrote {out} (keyframe 'home': every loop closed to {r:.2g}; largest "
        f"correction from the file's start pose {correction:.3g} rad or m)")
    return 0
