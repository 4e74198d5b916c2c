"""``loopdyn identify MODEL DATA.csv -o OUT``: a mechanism's inertial parameters and its
actuated joints' friction from measured motion and efforts (:mod:`loopdyn.
identification`); OUT, a folder, gets the identified model in the input's format
(:mod:`loopdyn.identified_model`) and ``identification.json``, the report."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import InputError
from .models import MODEL_HELP, add_model_options, load_model, named_values
from .util import check_output_folder, say, shown

REPORT = "identification.json"
WRITTEN = ("mjcf", "urdf-loops", "mechanism")  # the kinds identified_files writes


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``identify`` to the subparsers ``sub``."""
    p = sub.add_parser(
        "identify", help="inertial and friction parameters from measured motion and efforts",
        description="Estimate the inertial parameters of every body and the actuated "
        "joints' viscous and Coulomb friction from measured actuated-joint motion and "
        "efforts (the efforts file's columns: t, one per actuator, <name>.q, optionally "
        "<name>.qd and <name>.qdd; a Stewart robot's f1..., q1..., qd1...): the "
        "identifiable (base) combinations by weighted least squares, with standard "
        "deviations. OUT gets the identified model in the input's format and a report.")
    p.add_argument("robot", metavar="MODEL", help=MODEL_HELP)
    p.add_argument("data", metavar="DATA.csv", help="measured motion and efforts")
    p.add_argument("-o", "--output", required=True, metavar="OUT",
                   help="output folder: the identified model and identification.json")
    p.add_argument("--noise", metavar="NAME=SIGMA,...", help="the efforts' noise "
                   "(standard deviation, N or N m) per actuator, for the weights; default: "
                   "estimated from the residuals of an unweighted fit")
    p.add_argument("--report-only", action="store_true", help="write identification.json "
                   "only (no model: a Stewart robot's description, or inertias that the "
                   "data leave unphysical)")
    p.add_argument("--quiet", action="store_true", help="no closing line")
    add_model_options(p)
    p.set_defaults(func=_cmd_identify)


def _cmd_identify(args: argparse.Namespace) -> int:
    import json

    import numpy as np

    from ..api import identify, read_measurements
    from ..fileutil import write_atomic, write_together
    from ..identified_model import identified_files
    from ..loading import model_kind

    out = Path(args.output)
    check_output_folder(out)
    if getattr(args, "task", None):
        raise InputError(None, "--task", "identify reads the actuated joints' measured "
                         "motion: a task frame does not apply")
    kind = model_kind(args.robot, getattr(args, "loops", None))
    if not args.report_only and kind not in WRITTEN:
        raise InputError(None, "MODEL", "the identified model is written for MJCF, URDF "
                         "with loops and mechanism files; a Stewart robot's description "
                         "keeps its own inertias: give --report-only (the report has every "
                         "parameter)")
    model = load_model(args)
    data = read_measurements(args.data, model)
    names = list(model.mech.actuated)
    noise = None
    if args.noise is not None:
        noise = named_values(args.noise, names, "--noise", default=float("nan"),
                             noun=f"an actuator ({', '.join(names)})",
                             expected="NAME=SIGMA", positive="not a positive number")
        if np.isnan(noise).any():
            missing = [n for n, v in zip(names, noise) if np.isnan(v)]
            raise InputError(None, "--noise", f"give every actuator's noise (missing "
                             f"{', '.join(missing)})")
    result = identify(model, data, noise=noise)
    report = result.report()
    report["model"] = str(args.robot)
    report["data"] = str(args.data)
    report["derived"] = list(data.derived)
    files: list[tuple[Path, str]] = []
    if not args.report_only:
        files = identified_files(kind, Path(model.mech.source), model.mech, result.prior,
                                 result.parameters, out,
                                 None if getattr(args, "loops", None) is None
                                 else Path(args.loops))
    out.mkdir(exist_ok=True)
    with write_together():
        for path, text in files:
            write_atomic(path, text)
        write_atomic(out / REPORT, json.dumps(report, indent=2) + "\n")
    worst = int(np.argmax(result.rms / np.maximum(result.rms_prior, 1e-300)))
    say(args, f"wrote {shown(out)} ({', '.join(p.name for p, _ in files + [(out / REPORT, '')])}"
        f"): {len(result.base)} base parameters from {result.samples} samples, condition "
        f"number {result.condition:.3g}; efforts' residual RMS {result.rms.max():.3g} "
        f"(the model's own: {result.rms_prior.max():.3g}; largest for "
        f"{result.columns[worst]})")
    return 0
