"""The figures of ``loopdyn envelope`` (PNG, matplotlib's Agg canvas): maps of the
effort and rate margins and of the dynamic capability over pairs of moving coordinates,
and the requirements per actuator."""

from __future__ import annotations

import io

import numpy as np

from . import bounds
from .run import EnvelopeResult

Array = np.ndarray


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
    order = PAIRS if result.platform else bounds.pairs(result.spec.coords.size)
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
        ax.set_xticks(x, [f"leg {j}" for j in x] if result.platform else
                      list(result.columns[0]))
        ax.legend(fontsize=8, loc="lower right")
    ax_f.set_ylabel(f"effort [{acts[0].units[0]}]")
    ax_r.set_ylabel(f"rate [{acts[0].units[1]}]")
    return fig


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()
