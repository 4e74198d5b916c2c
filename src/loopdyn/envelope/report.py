"""The tables of ``loopdyn envelope`` (CSV and the JSON summary); the figures are
:mod:`loopdyn.envelope.figures`', the page :mod:`loopdyn.envelope.page`'s, and
:mod:`loopdyn.envelope.output` writes them all together."""

from __future__ import annotations

import io
import math

import numpy as np

from .._version import __version__
from .run import EnvelopeResult
from .spec import ACCELERATION_COLUMNS, POSE_COLUMNS, UNITS, VELOCITY_COLUMNS
from .sweep import STATUS

Array = np.ndarray

__all__ = ["ACCELERATION_COLUMNS", "FILES", "POSE_COLUMNS", "VELOCITY_COLUMNS",
           "summary"]


FILES = ("requirements.csv", "requirements.json", "violations.csv", "margins.csv",
         "capability.csv", "margins.png", "margins-worst.png", "rate-margins.png",
         "capability.png", "requirements.png", "report.html")
EXACTNESS = (
    "Exact over the envelope at every sampled pose: the efforts are affine in the "
    "acceleration (maximum at a vertex of the acceleration box) and quadratic in the "
    "velocity (maximum found by enumerating every face of the velocity box and its "
    "stationary point); the rates are linear in the velocity (maximum at a vertex). "
    "Between sampled poses nothing is claimed.")


def _num(x) -> str:
    """A CSV number: 10 significant digits, empty for NaN."""
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    x = float(x)
    return "" if math.isnan(x) else f"{x:.10g}"


def _block(values: Array) -> list[str]:
    """The rows of a 2-D float array as CSV text (10 significant digits, NaN empty)."""
    values = np.asarray(values, dtype=float)
    if values.shape[1] == 0:
        return [""] * len(values)
    buf = io.StringIO()
    np.savetxt(buf, values, fmt="%.10g", delimiter=",")
    lines = buf.getvalue().splitlines()
    if np.isnan(values).any():
        lines = [",".join("" if c == "nan" else c for c in line.split(",")) for line in lines]
    return lines


def _csv(header: list[str], columns: list) -> str:
    """CSV text from columns: each a list of strings, or a float array (n,) or (n, k)."""
    parts = []
    for col in columns:
        if isinstance(col, list):
            parts.append(col)
        else:
            col = np.asarray(col, dtype=float)
            parts.append(_block(col.reshape(len(col), -1)) if len(col) else [])
    rows = [",".join(cells) for cells in zip(*parts)]
    return ",".join(header) + "\n" + "".join(r + "\n" for r in rows)


def poses(result: EnvelopeResult) -> Array:
    """The absolute poses (n, d): a platform's x, y, z [m], roll, pitch, yaw [rad]; a
    mechanism's coordinates."""
    return result.home[None, :] + result.offsets


# --- tables ---------------------------------------------------------------------------

def requirements_csv(result: EnvelopeResult) -> str:
    P, C = poses(result), result.spec.coords
    header = (["actuator", "name", "effort_unit", "max_effort", "effort_rating",
               "effort_margin", "effort_sign", "static_effort", "effort_pose"]
              + [f"effort_{c}" for c in C.columns] + list(C.velocity_columns)
              + list(C.acceleration_columns)
              + ["rate_unit", "max_rate", "rate_rating", "rate_margin", "rate_pose"]
              + [f"rate_{c}" for c in C.columns] + [f"rate_{c}" for c in C.velocity_columns])
    A = result.actuators
    return _csv(header, [
        [str(a.index + 1) for a in A], [a.name for a in A], [a.units[0] for a in A],
        np.array([[a.effort, a.effort_limit, a.effort_margin, a.effort_sign,
                   a.effort_at_rest] for a in A]),
        [str(a.effort_pose + 1) for a in A],
        np.array([np.concatenate([P[a.effort_pose], a.effort_velocity,
                                  a.effort_acceleration]) for a in A]),
        [a.units[1] for a in A],
        np.array([[a.rate, a.rate_limit, a.rate_margin] for a in A]),
        [str(a.rate_pose + 1) for a in A],
        np.array([np.concatenate([P[a.rate_pose], a.rate_velocity]) for a in A])])


def _index(values: Array) -> list[str]:
    """1-based indices, empty where negative or NaN."""
    return ["" if not (v >= 0) else str(int(v) + 1) for v in values]


def margins_csv(result: EnvelopeResult) -> str:
    P, f = poses(result), result.fields
    em, ew = result.effort_margin()
    rm, rw = result.rate_margin()
    efforts, rates = result.columns
    header = (["pose", *result.spec.coords.columns, "status"]
              + [f"{c}_max" for c in efforts] + [f"{c}_max" for c in rates]
              + ["effort_margin", "effort_worst", "rate_margin", "rate_worst", "cond"])
    n = len(P)
    return _csv(header, [[str(i + 1) for i in range(n)], P,
                         [STATUS[s] for s in result.status], f["effort"], f["rate"], em,
                         _index(ew), rm, _index(rw), f["cond"]])


def capability_csv(result: EnvelopeResult) -> str:
    P, f = poses(result), result.fields
    C = result.spec.coords
    header = ["pose", *C.columns, "status", "ball_rest", "box_rest", "ball", "box",
              "ball_actuator"]
    for d in C.names:
        header += [f"{d}_max_rest", f"{d}_min_rest", f"{d}_max", f"{d}_min"]
    n = len(P)
    axes = np.stack([f["rest_axis_max"], f["rest_axis_min"], f["cap_axis_max"],
                     f["cap_axis_min"]], axis=2).reshape(n, 4 * C.size)
    return _csv(header, [[str(i + 1) for i in range(n)], P,
                         [STATUS[s] for s in result.status],
                         np.stack([f["rest_ball"], f["rest_box"], f["cap_ball"],
                                   f["cap_box"]], axis=1),
                         _index(f["cap_ball_actuator"]), axes])


def violations_csv(result: EnvelopeResult) -> str:
    """One row per pose out of reach or past a rating."""
    P = poses(result)
    header = ["pose", *result.spec.coords.columns, "kind", "effort_over", "effort_ratio",
              "rate_over", "rate_ratio", "message"]
    viol = result.violations()
    idx = [v.pose for v in viol]
    return _csv(header, [[str(i + 1) for i in idx], P[idx].reshape(len(idx), P.shape[1]),
                         [v.kind for v in viol],
                         [" ".join(str(j + 1) for j in v.effort_over) for v in viol],
                         np.array([v.effort_ratio for v in viol]),
                         [" ".join(str(j + 1) for j in v.rate_over) for v in viol],
                         np.array([v.rate_ratio for v in viol]),
                         ['"' + v.message.replace('"', "'") + '"' for v in viol]])


def _clean(x):
    """JSON-safe: NaN and infinities as null, arrays as lists."""
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return _clean(x.tolist())
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    return x


def capability_summary(result: EnvelopeResult) -> dict:
    """Over the reachable poses: the smallest guaranteed figures (the workspace-wide
    guarantee) and where they occur."""
    f, ok = result.fields, result.reachable
    out: dict[str, object] = {}
    for key in ("rest_ball", "rest_box", "cap_ball", "cap_box"):
        v = np.where(ok, f[key], np.nan)
        if np.isnan(v).all():  # no ratings: no capability
            out[key] = {"min": float("nan"), "pose": None}
            continue
        i = int(np.nanargmin(v))
        out[key] = {"min": float(v[i]), "pose": i + 1}
    axes: dict[str, dict] = {}
    for k, d in enumerate(result.spec.coords.names):
        axes[d] = {}
        for when in ("rest", "cap"):
            hi = np.where(ok, f[f"{when}_axis_max"][:, k], np.nan)
            lo = np.where(ok, f[f"{when}_axis_min"][:, k], np.nan)
            label = "rest" if when == "rest" else "moving"
            axes[d][label] = {"max": _nanmin(hi), "min": _nanmax(lo)}
    out["axes"] = axes
    return out


def _nanmin(v: Array) -> float:
    return float(np.nanmin(v)) if np.isfinite(v).any() else float("nan")


def _nanmax(v: Array) -> float:
    return float(np.nanmax(v)) if np.isfinite(v).any() else float("nan")


def summary(result: EnvelopeResult) -> dict:
    """The content of requirements.json."""
    spec = result.spec
    counts = {s: int((result.status == k).sum()) for k, s in enumerate(STATUS)}
    viol = result.violations()
    P, C = poses(result), spec.coords
    key = "pose_xyz_rpy" if result.platform else "pose_coordinates"
    acts = []
    for a in result.actuators:
        acts.append({
            "actuator": a.index + 1, "name": a.name, "units": {"effort": a.units[0],
                                                              "rate": a.units[1]},
            "max_effort": a.effort, "effort_rating": a.effort_limit,
            "effort_margin": a.effort_margin, "static_effort": a.effort_at_rest,
            "effort_at": {"pose": a.effort_pose + 1,
                          key: P[a.effort_pose], "sign": a.effort_sign,
                          "velocity": dict(zip(C.velocity_columns, a.effort_velocity)),
                          "acceleration": dict(zip(C.acceleration_columns,
                                                   a.effort_acceleration))},
            "max_rate": a.rate, "rate_rating": a.rate_limit, "rate_margin": a.rate_margin,
            "rate_at": {"pose": a.rate_pose + 1, key: P[a.rate_pose],
                        "velocity": dict(zip(C.velocity_columns, a.rate_velocity))},
        })
    envelope = {d: {"excursion": spec.excursion[k].tolist(), "velocity": spec.velocity[k],
                    "acceleration": spec.acceleration[k],
                    "units": list(UNITS[bool(C.angular[k])])}
                for k, d in enumerate(C.names)}
    extra = {} if result.platform and result.task is None else {
        "coordinates": list(C.columns), "task": result.task}
    return _clean({
        "format": "loopdyn-envelope/1", "loopdyn": __version__, "robot": result.robot_name,
        **extra,
        "title": spec.title, "spec": spec.source, "platform_mass": result.mass,
        "payload": None if spec.payload is None else {
            "mass": spec.payload.mass, "com": spec.payload.com,
            "inertia": spec.payload.inertia},
        "envelope": envelope,
        "sampling": {"method": spec.method, "poses": len(result.status),
                     "points": list(spec.points) if spec.method == "grid" else None,
                     "samples": spec.samples if spec.method == "sobol" else None,
                     "seed": spec.seed if spec.method == "sobol" else None,
                     "chunk": spec.chunk},
        "poses": counts, "violations": len(viol),
        "violations_by_kind": {k: sum(1 for v in viol if v.kind == k) for k in
                               sorted({v.kind for v in viol})},
        "actuators": acts, "capability": capability_summary(result),
        "method": EXACTNESS,
        "timing": {"seconds": result.seconds, "workers": result.workers,
                   "tasks": len(result.task_seconds),
                   "task_seconds_mean": float(np.mean(result.task_seconds)),
                   "task_seconds_max": float(np.max(result.task_seconds)),
                   "ms_per_pose": 1e3 * float(np.sum(result.task_seconds))
                   / len(result.status)},
    })


# --- figures ----------------------------------------------------------------------------


# --- the HTML report ------------------------------------------------------------------


