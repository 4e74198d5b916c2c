"""The self-contained HTML report of ``loopdyn envelope`` (the figures inlined as data
URIs, no network resource, no script)."""

from __future__ import annotations

import base64
import html
import math

import numpy as np

from .._version import __version__
from .report import EXACTNESS, poses, summary
from .run import EnvelopeResult
from .sweep import STATUS

Array = np.ndarray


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
    if result is not None and not result.platform:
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
    word = "platform" if result.platform and result.task is None else "task body"
    return (f"{word} mass {result.mass:.5g} kg"
            + ("" if payload is None else f" (with a payload of {payload.mass:.5g} kg)"))


def _envelope_note(result: EnvelopeResult) -> str:
    if result.task is None and result.platform:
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
    if result.platform:
        return "x y z m, r p y deg"
    C = result.spec.coords
    return " ".join(C.columns) + ": " + ", ".join(sorted({"deg" if a else "m"
                                                          for a in C.angular}))


def _pose_text(p: Array, result: EnvelopeResult | None = None) -> str:
    if result is not None and not result.platform:
        return " ".join(f"{math.degrees(x) if a else x:+.3f}"
                        for x, a in zip(p, result.spec.coords.angular))
    return (f"{p[0]:+.3f} {p[1]:+.3f} {p[2]:+.3f}  {math.degrees(p[3]):+.1f} "
            f"{math.degrees(p[4]):+.1f} {math.degrees(p[5]):+.1f}")
