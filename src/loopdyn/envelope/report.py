"""The files of ``loopdyn envelope``: tables (CSV, JSON), figures (PNG, matplotlib's Agg
canvas) and a self-contained HTML report (the figures inlined as data URIs, no
network resource), written atomically and together (all or none)."""

from __future__ import annotations

import base64
import html
import io
import json
import math
from pathlib import Path

import numpy as np

from .._version import __version__
from ..fileutil import write_atomic, write_together
from .run import EnvelopeResult
from . import bounds
from .spec import ACCELERATION_COLUMNS, DOFS, POSE_COLUMNS, UNITS, VELOCITY_COLUMNS
from .sweep import STATUS

Array = np.ndarray

__all__ = ["ACCELERATION_COLUMNS", "FILES", "POSE_COLUMNS", "VELOCITY_COLUMNS",
           "write_report"]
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


def _platform(result: EnvelopeResult) -> bool:
    """Whether the coordinates are a whole platform pose (the version-1 layout)."""
    return result.spec.coords.names == DOFS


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
    key = "pose_xyz_rpy" if _platform(result) else "pose_coordinates"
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
    extra = {} if _platform(result) else {"coordinates": list(C.columns),
                                          "task": result.task}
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

PAIRS = ((0, 1), (0, 2), (1, 2), (3, 4), (3, 5), (4, 5), (2, 3), (2, 4), (0, 4), (1, 3))


def _axis_values(x: Array, spec_method: str) -> tuple[Array, Array]:
    """Bin edges and the bin index of each value along one degree of freedom."""
    values = np.unique(x)
    if spec_method == "grid" or len(values) <= 12:
        mids = (values[1:] + values[:-1]) / 2
        step = (values[-1] - values[0]) / max(1, len(values) - 1) or 1.0
        edges = np.concatenate([[values[0] - step / 2], mids, [values[-1] + step / 2]])
        return edges, np.searchsorted(values, x)
    edges = np.linspace(values[0], values[-1], 13)
    return edges, np.clip(np.searchsorted(edges, x, side="right") - 1, 0, 11)


def _shown(result: EnvelopeResult, k: int, v: Array) -> Array:
    return np.degrees(v) if result.spec.coords.angular[k] else v


def _label(result: EnvelopeResult, k: int) -> str:
    C = result.spec.coords
    return f"{C.names[k]} from home [{'deg' if C.angular[k] else 'm'}]"


def _at_home(X: Array, k: int) -> Array:
    """Poses whose offset along degree of freedom k is 0 (home's value)."""
    span = float(np.ptp(X[:, k])) or 1.0
    return np.abs(X[:, k]) <= 1e-9 * span


def _map_figure(result: EnvelopeResult, value: Array, title: str, label: str,
                centre: float, *, worst: bool = False):
    """Panels over pairs of moving degrees of freedom (offsets from home), ``centre``
    the middle colour (red below, green above); grey: no reachable pose in the cell.

    Each panel is the slice through home (the other degrees of freedom at home's value)
    where the sampling has home's value on all of them (a grid with an odd number of
    points on symmetric excursions), else — and with ``worst`` — every cell holds the
    smallest ``value`` of the poses projecting into it (the worst case over the other
    degrees of freedom)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import Normalize
    from matplotlib.figure import Figure

    moving = [k for k in range(result.spec.coords.size) if result.spec.moving[k]]
    order = PAIRS if _platform(result) else bounds.pairs(result.spec.coords.size)
    pairs = [p for p in order if p[0] in moving and p[1] in moving][:6]
    n_panels = max(1, len(pairs))
    cols = min(3, n_panels)
    rows = (n_panels + cols - 1) // cols
    width, height = 4.2 * cols + 1.4, 3.6 * rows + 0.9
    fig = Figure(figsize=(width, height), dpi=90)
    FigureCanvasAgg(fig)
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).ravel()
    fig.subplots_adjust(left=0.8 / width, right=1 - 1.3 / width, bottom=0.6 / height,
                        top=1 - 0.75 / height, wspace=0.32, hspace=0.45)
    fig.suptitle(f"{result.robot_name}: {title}\n"
                 + ("worst case over the other degrees of freedom (each cell: its worst "
                    "reachable pose)" if worst else "slices through home where sampled, "
                    "else the worst case over the other degrees of freedom")
                 + "; grey: no reachable pose", fontsize=10)
    ok = result.reachable
    good = ok & np.isfinite(value)
    X = result.offsets
    finite = value[good]
    lo = float(finite.min()) if finite.size else centre - 1
    hi = float(finite.max()) if finite.size else centre + 1
    span = max(abs(lo - centre), abs(hi - centre), 1e-3 * max(1.0, abs(centre)))
    norm = Normalize(vmin=centre - span, vmax=centre + span)  # the centre is the midcolour
    image = None
    panels: list[tuple[int, int] | None] = list(pairs) or [None]
    for ax, pair in zip(axes, panels):
        if pair is None:  # fewer than two moving degrees of freedom
            if moving:
                k = moving[0]
                edges, idx = _axis_values(X[:, k], result.spec.method)
                line = np.full(len(edges) - 1, np.nan)
                np.fmin.at(line, idx[good], value[good])
                mids = (edges[1:] + edges[:-1]) / 2
                ax.plot(_shown(result, k, mids), line, "o-")
                ax.axhline(centre, color="k", ls="--", lw=0.8)
                ax.set_xlabel(_label(result, k))
                ax.set_ylabel(label)
            else:
                ax.text(0.5, 0.5, f"one pose: {label} = {np.nanmin(value):.4g}",
                        ha="center", va="center", transform=ax.transAxes)
                ax.set_axis_off()
            continue
        a, b = pair
        sel = np.ones(len(X), dtype=bool)
        hidden = [k for k in moving if k not in pair]
        homes = [_at_home(X, k) for k in hidden]
        slice_ = not worst and all(h.any() for h in homes)
        if slice_:
            for h in homes:
                sel &= h
        ea, ia = _axis_values(X[:, a], result.spec.method)
        eb, ib = _axis_values(X[:, b], result.spec.method)
        na, nb = len(ea) - 1, len(eb) - 1
        cell = ib * na + ia
        use = good & sel
        cells = np.full(na * nb, np.inf)
        np.minimum.at(cells, cell[use], value[use])
        grid = np.where(np.isinf(cells), np.nan, cells).reshape(nb, na)
        ax.set_facecolor("#bdbdbd")
        image = ax.pcolormesh(_shown(result, a, ea), _shown(result, b, eb),
                              np.ma.masked_invalid(grid),
                              cmap="RdYlGn", norm=norm, shading="flat")
        ax.set_title("slice through home" if slice_ else "worst over the others",
                     fontsize=9)
        ax.set_xlabel(_label(result, a))
        ax.set_ylabel(_label(result, b))
    for ax in axes[len(panels):]:
        ax.set_axis_off()
    if image is not None:
        cax = fig.add_axes((1 - 1.05 / width, 0.12, 0.18 / width, 0.72))
        fig.colorbar(image, cax=cax, label=label)
    return fig


def figure_margins(result: EnvelopeResult, *, worst: bool = False):
    m, _ = result.effort_margin()
    return _map_figure(result, m, "effort margin of the worst actuator over every velocity "
                       "and acceleration of the envelope", "effort margin 1 - max|f|/rating",
                       0.0, worst=worst)


def figure_rate_margins(result: EnvelopeResult):
    m, _ = result.rate_margin()
    return _map_figure(result, m, "rate margin of the worst actuator over every velocity "
                       "of the envelope", "rate margin 1 - max|qd|/rating", 0.0)


def figure_capability(result: EnvelopeResult):
    return _map_figure(result, result.fields["cap_ball"], "acceleration guaranteed in "
                       "every direction at every velocity of the envelope (ball radius, "
                       "in units of the envelope's accelerations)", "ball radius", 1.0)


def figure_requirements(result: EnvelopeResult):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9.0, 6.0), dpi=90)
    FigureCanvasAgg(fig)
    ax_f, ax_r = fig.subplots(2, 1)
    fig.subplots_adjust(left=0.1, right=0.97, bottom=0.06, top=0.92, hspace=0.25)
    fig.suptitle(f"{result.robot_name}: what each actuator must deliver over the envelope")
    acts = result.actuators
    x = np.arange(1, len(acts) + 1)
    ax_f.bar(x - 0.2, [a.effort for a in acts], 0.4, label="worst case |effort|")
    ax_f.bar(x + 0.2, [a.effort_at_rest for a in acts], 0.4, label="largest static |effort|")
    ax_r.bar(x, [a.rate for a in acts], 0.5, label="worst case |rate|", color="#2ca02c")
    for ax, limits in ((ax_f, result.effort_limit), (ax_r, result.velocity_limit)):
        for j, lim in enumerate(limits):
            if np.isfinite(lim):
                ax.hlines(lim, j + 0.55, j + 1.45, colors="k", linestyles="--",
                          label="rating" if j == 0 else None)
        ax.set_xticks(x, [f"leg {j}" for j in x] if _platform(result) else
                      list(result.columns[0]))
        ax.legend(fontsize=8, loc="lower right")
    ax_f.set_ylabel(f"effort [{acts[0].units[0]}]")
    ax_r.set_ylabel(f"rate [{acts[0].units[1]}]")
    return fig


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()


# --- the HTML report ------------------------------------------------------------------

_CSS = """
body{font-family:system-ui,Segoe UI,Helvetica,Arial,sans-serif;margin:2em auto;max-width:72em;
color:#222;line-height:1.4;padding:0 1em}
h1{font-size:1.6em}h2{font-size:1.25em;margin-top:1.8em;border-bottom:1px solid #ccc}
table{border-collapse:collapse;margin:0.6em 0;font-size:0.9em}
th,td{border:1px solid #bbb;padding:0.25em 0.6em;text-align:right}
th{background:#eee}td.l,th.l{text-align:left}
.bad{color:#b00020;font-weight:600}.ok{color:#1b7a1b}
img{max-width:100%;border:1px solid #ddd;margin:0.5em 0}
p.note{font-size:0.9em;color:#444}
"""


def _table(header: list[str], rows: list[list], left: int = 1) -> str:
    out = ["<table><tr>" + "".join(f'<th class="l">{html.escape(h)}</th>' if i < left else
                                   f"<th>{html.escape(h)}</th>" for i, h in enumerate(header))
           + "</tr>"]
    for row in rows:
        cells = []
        for i, c in enumerate(row):
            cls = ' class="l"' if i < left else ""
            cells.append(f"<td{cls}>{c if isinstance(c, str) else html.escape(_fmt(c))}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    return "\n".join(out) + "</table>"


def _fmt(x) -> str:
    if x is None:
        return "–"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    x = float(x)
    return "–" if not math.isfinite(x) else f"{x:.4g}"


def _rating(x: float, unit: str) -> str:
    return "none" if not math.isfinite(x) else f"{x:.6g} {unit}"


def _pct(m: float) -> str:
    if not math.isfinite(m):
        return "no rating"
    cls = "bad" if m < 0 else "ok"
    return f'<span class="{cls}">{100 * m:.1f} %</span>'


def _vec(v: Array, accel: bool = False, result: EnvelopeResult | None = None) -> str:
    """A velocity (or acceleration) in DOFS order: linear part and angular part in deg
    (a mechanism's coordinates: each by its column, angles in deg)."""
    if result is not None and not _platform(result):
        C = result.spec.coords
        names = C.acceleration_columns if accel else C.velocity_columns
        return html.escape(", ".join(
            f"{n} {np.degrees(x) if ang else x:.3g}" for n, x, ang in zip(names, v, C.angular)))
    lin = ", ".join(f"{x:.3g}" for x in v[:3])
    ang = ", ".join(f"{np.degrees(x):.3g}" for x in v[3:])
    if accel:
        return html.escape(f"a ({lin}) m/s², ω̇ ({ang}) deg/s²")
    return html.escape(f"v ({lin}) m/s, ω ({ang}) deg/s")


def report_html(result: EnvelopeResult, pngs: dict[str, bytes]) -> str:
    spec, s = result.spec, summary(result)
    title = spec.title or f"{result.robot_name}: motion envelope"
    P, C = poses(result), spec.coords
    env_rows = []
    for k, d in enumerate(C.names):
        ang = bool(C.angular[k])
        conv = np.degrees if ang else (lambda x: x)
        unit = ("deg", "deg/s", "deg/s²") if ang else ("m", "m/s", "m/s²")
        lo, hi = conv(spec.excursion[k])
        env_rows.append([d, f"{lo:+.4g} … {hi:+.4g} {unit[0]}",
                         f"±{conv(spec.velocity[k]):.4g} {unit[1]}",
                         f"±{conv(spec.acceleration[k]):.4g} {unit[2]}"])
    counts = s["poses"]
    n = len(result.status)
    pose_rows = [[name, counts[name]] for name in STATUS if counts[name]]
    req_rows = []
    for a in result.actuators:
        fu, ru = a.units
        req_rows.append([html.escape(a.name), f"{a.effort:.5g} {fu}",
                         _rating(a.effort_limit, fu), _pct(a.effort_margin),
                         f"{a.effort_at_rest:.5g} {fu}", f"{a.rate:.4g} {ru}",
                         _rating(a.rate_limit, ru), _pct(a.rate_margin),
                         html.escape(_pose_text(P[a.effort_pose], result)),
                         _vec(a.effort_velocity, result=result),
                         _vec(a.effort_acceleration, accel=True, result=result)])
    cap = s["capability"]
    cap_rows = []
    for k, d in enumerate(C.names):
        ax = cap["axes"][d]
        acc_unit = "deg/s²" if C.angular[k] else "m/s²"
        deg = bool(C.angular[k])

        def conv(x, deg=deg):
            return None if x is None else (math.degrees(x) if deg else x)
        cap_rows.append([d, _fmt(conv(ax["rest"]["max"])), _fmt(conv(ax["rest"]["min"])),
                         _fmt(conv(ax["moving"]["max"])), _fmt(conv(ax["moving"]["min"])),
                         acc_unit, _fmt(conv(spec.acceleration[k]))])
    viol = result.violations()
    shown = viol[:50]
    viol_rows = [[v.pose + 1, html.escape(_pose_text(P[v.pose], result)), v.kind,
                  html.escape(v.message)] for v in shown]
    imgs = "\n".join(f'<h3>{html.escape(caption)}</h3><img alt="{html.escape(name)}" '
                     f'src="data:image/png;base64,{base64.b64encode(pngs[name]).decode()}">'
                     for name, caption in (
                         ("requirements.png", "Requirements per actuator"),
                         ("margins.png", "Effort margin over the workspace"),
                         ("margins-worst.png", "Effort margin, worst over the others"),
                         ("rate-margins.png", "Rate margin over the workspace"),
                         ("capability.png", "Dynamic capability over the workspace")))
    timing = s["timing"]
    body = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>
<style>{_CSS}</style></head><body>
<h1>{html.escape(title)}</h1>
<p>Robot <b>{html.escape(result.robot_name)}</b>, {_mass_text(result)};
envelope <code>{html.escape(str(spec.source))}</code>; loopdyn {__version__}.</p>
<h2>Motion envelope</h2>
<p class="note">{_envelope_note(result)}
Every combination within these boxes is covered.</p>
{_table([C.what, "excursion", "velocity", "acceleration"], env_rows, 4)}
<p>Sampling: {spec.method}, {n} poses; reachable {counts['ok']} of {n}.</p>
{_table(["poses", "count"], pose_rows)}
<h2>Actuator requirements</h2>
<p class="note">{html.escape(EXACTNESS)} Margin = 1 − requirement / rating.</p>
{_table(["actuator", "max |effort|", "rating", "margin", "max static", "max |rate|",
         "rating", "margin", f"max |effort| at pose ({_pose_units(result)})",
         "velocity there", "acceleration vertex there"], req_rows)}
<h2>Dynamic capability</h2>
<p class="note">At each pose the accelerations the effort ratings allow form a polytope
{{ṫ : |A ṫ + b| ≤ f_max}}. Largest acceleration guaranteed in every direction (the ball
about 0 inside the polytope, in units of the envelope's accelerations): at rest
{_fmt(cap['rest_ball']['min'])}, at every velocity of the envelope
{_fmt(cap['cap_ball']['min'])} (smallest over the reachable poses; 1 means the ball
inscribed in the envelope's acceleration box). Whole acceleration box scale (1: every
combination of the envelope's accelerations): at rest {_fmt(cap['rest_box']['min'])},
moving {_fmt(cap['cap_box']['min'])}. Along each axis alone, the acceleration
available at every reachable pose:</p>
{_table(["axis", "max at rest", "min at rest", "max moving", "min moving", "unit",
         "envelope ±"], cap_rows)}
<h2>Figures</h2>
{imgs}
<h2>Violations</h2>
<p>{len(viol)} of {n} poses out of reach or past a rating{'' if len(viol) <= 50
                                                           else '; the first 50'}.
The full list is in <code>violations.csv</code>.</p>
{_table(["pose", f"pose ({_pose_units(result)})", "kind", "what"], viol_rows, 4)
 if viol_rows else ""}
<h2>Run</h2>
<p class="note">{timing['tasks']} tasks of up to {spec.chunk} poses on {html.escape(
        result.workers)}: {timing['seconds']:.3g} s wall time, {timing['ms_per_pose']:.3g} ms
of work per pose.</p>
</body></html>
"""
    return body


def _mass_text(result: EnvelopeResult) -> str:
    payload = result.spec.payload
    if not math.isfinite(result.mass):
        return "no task frame"
    word = "platform" if _platform(result) and result.task is None else "task body"
    return (f"{word} mass {result.mass:.5g} kg"
            + ("" if payload is None else f" (with a payload of {payload.mass:.5g} kg)"))


def _envelope_note(result: EnvelopeResult) -> str:
    if result.task is None and _platform(result):
        return ("Excursions about home (x, y, z of the platform-frame origin; roll, pitch,\n"
                "yaw added to home's), velocities and accelerations as ± half-ranges: the "
                "platform-frame\norigin's velocity and acceleration and the angular "
                "velocity and acceleration, world axes.")
    if result.task is not None:
        return html.escape(
            f"Excursions of the task frame {result.task} about home (x, y, z of its origin; "
            "roll, pitch, yaw added to home's), velocities and accelerations as ± "
            "half-ranges: its origin's velocity and acceleration and its angular velocity "
            "and acceleration, world axes.")
    return ("Excursions of the actuated joints about home, their rates and accelerations, "
            "as ± half-ranges (angles in degrees).")


def _pose_units(result: EnvelopeResult) -> str:
    if _platform(result):
        return "x y z m, r p y deg"
    C = result.spec.coords
    return " ".join(C.columns) + ": " + ", ".join(sorted({"deg" if a else "m"
                                                          for a in C.angular}))


def _pose_text(p: Array, result: EnvelopeResult | None = None) -> str:
    if result is not None and not _platform(result):
        return " ".join(f"{math.degrees(x) if a else x:+.3f}"
                        for x, a in zip(p, result.spec.coords.angular))
    return (f"{p[0]:+.3f} {p[1]:+.3f} {p[2]:+.3f}  {math.degrees(p[3]):+.1f} "
            f"{math.degrees(p[4]):+.1f} {math.degrees(p[5]):+.1f}")


def _writer(data: bytes):
    def write(fh) -> None:
        fh.write(data)
    return write


def write_report(result: EnvelopeResult, folder: str | Path) -> list[Path]:
    """Every output file in ``folder`` (which must exist), all or none."""
    folder = Path(folder)
    pngs = {"margins.png": _png(figure_margins(result)),
            "margins-worst.png": _png(figure_margins(result, worst=True)),
            "rate-margins.png": _png(figure_rate_margins(result)),
            "capability.png": _png(figure_capability(result)),
            "requirements.png": _png(figure_requirements(result))}
    texts = {"requirements.csv": requirements_csv(result),
             "requirements.json": json.dumps(summary(result), indent=1, ensure_ascii=False)
             + "\n",
             "violations.csv": violations_csv(result), "margins.csv": margins_csv(result),
             "capability.csv": capability_csv(result),
             "report.html": report_html(result, pngs)}
    with write_together():
        for name, data in pngs.items():
            write_atomic(folder / name, _writer(data))
        for name, text in texts.items():
            write_atomic(folder / name, text)
    return [folder / name for name in FILES]
