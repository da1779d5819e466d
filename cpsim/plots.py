"""Figures of a run: plan against actual per driven joint, the phase (r, s), the torques.

Perturbation windows are shaded as in the paper's Fig. 2. Matplotlib stays in this module,
and pyplot out of it: a Figure on the Agg canvas draws the same PNG without pyplot's figure
manager, backends and global state (a run's process stays smaller, see tests/
test_run_memory.py).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from cpsim.kinds import KINDS

#: Resolution of plot.png [dots per inch]; also the figure's own, so that the layout pass and
#: the saved image share one Agg renderer (its pixel buffer is ~6 MB) instead of making two.
_DPI = 110
#: Width of plot.png [in].
_FIG_WIDTH_IN = 9
#: Colour of each perturbation kind's shading (each kind's own, from the registry).
KIND_COLOURS = {name: k.colour for name, k in KINDS.items()}


def shade_perturbations(ax: Any, perturbations: list[dict[str, Any]], label: bool = False) -> None:
    """Shade each window (a line for instantaneous events) on an axis."""
    for p in perturbations:
        colour = KIND_COLOURS.get(p["kind"], "tab:gray")
        if p["stop_s"] > p["start_s"]:
            ax.axvspan(p["start_s"], p["stop_s"], color=colour, alpha=0.12,
                       label=p["label"] if label else None)
        else:
            ax.axvline(p["start_s"], color=colour, ls="--", lw=1,
                       label=p["label"] if label else None)


def trace(ax: Any, t: np.ndarray, y: np.ndarray, **style: Any) -> None:
    """``ax.plot(t, y, **style)`` through the points that show at the figure's resolution:
    per pixel column of the figure, the first, lowest, highest and last sample (in time order),
    so the line covers the pixels the full series covers. A 10 s log's 10001 samples per line
    became ~4 copies each in matplotlib (its Line2D copies x and y and stacks them); the saved
    figure looks the same."""
    ax.plot(t[(keep := _shown(y, _FIG_WIDTH_IN * _DPI))], y[keep], **style)


def _shown(y: np.ndarray, columns: int) -> np.ndarray | slice:
    """Indices of ``y`` (n,) that :func:`trace` draws: all of them for a short or non-finite
    series, else the first, argmin, argmax and last of ``columns`` equal runs of samples."""
    n = len(y)
    if n <= 4 * columns or not np.isfinite(y).all():
        return slice(None)
    size = -(-n // columns)
    runs = np.concatenate([y, np.full(size * columns - n, y[-1])]).reshape(columns, size)
    start = np.arange(columns) * size
    idx = np.concatenate([start, start + runs.argmin(axis=1), start + runs.argmax(axis=1),
                          np.minimum(start + size - 1, n - 1)])
    return np.unique(np.minimum(idx, n - 1))


def plot_run(log: dict[str, np.ndarray], meta: dict[str, Any], path: str | Path) -> Path:
    """Write the run's figure (PNG) and return its path."""
    t = log["t"]
    driven, joints = meta["driven"], meta["joints"]
    didx = [joints.index(j) for j in driven]
    n = len(driven)
    extra = [k for k in ("subgoal_error", "clearance_m") if k in log]
    rows = n + 2 + len(extra)
    fig = Figure(figsize=(_FIG_WIDTH_IN, 1.7 * rows + 0.8), dpi=_DPI)
    FigureCanvasAgg(fig)
    axes = np.atleast_1d(fig.subplots(rows, 1, sharex=True))
    perts = meta["perturbations"]
    for i, (ax, name) in enumerate(zip(axes[:n], driven, strict=True)):
        trace(ax, t, log["plan_y"][:, i], color="tab:blue", lw=1.6, label="plan y")
        trace(ax, t, log["q"][:, didx[i]], color="k", lw=1.0, ls="--", label="actual q")
        trace(ax, t, log["goal"][:, i], color="tab:green", lw=0.8, ls=":", label="goal g")
        if "nominal_y" in log:  # what the coupling cannot move: the fair metrics' reference
            trace(ax, t, log["nominal_y"][:, i], color="0.55", lw=0.9, ls="-.",
                  label="nominal plan")
        ax.set_ylabel(f"{name}\n[rad]")
        shade_perturbations(ax, perts, label=(i == 0))
        if i == 0:
            ax.legend(loc="best", fontsize=7, ncol=4)
    ax = axes[n]
    for key, colour in (("phase_r", "tab:blue"), ("phase_s", "tab:orange")):
        for i in range(n):
            trace(ax, t, log[key][:, i], color=colour, lw=1)
    ax.plot([], [], color="tab:blue", label="r (progress)")
    ax.plot([], [], color="tab:orange", label="s (basis phase)")
    ax.set_ylabel("phase")
    ax.legend(loc="best", fontsize=7)
    shade_perturbations(ax, perts)
    ax = axes[n + 1]
    for i, name in enumerate(driven):
        trace(ax, t, log["tau"][:, didx[i]], lw=1, label=name)
    ax.set_ylabel("torque\n[N m]")
    ax.set_xlabel("time [s]")
    ax.legend(loc="best", fontsize=7, ncol=min(n, 4))
    shade_perturbations(ax, perts)
    for ax, key in zip(axes[n + 2:], extra, strict=True):
        if key == "subgoal_error":
            plot_subgoals(ax, t, log[key], meta["sequence"])
        else:
            trace(ax, t, log[key] * 100.0, color="tab:brown", lw=1.2, label="arm clearance")
            ax.axhline(0.0, color="k", lw=0.6)
            ax.set_ylabel("clearance\n[cm]")
            ax.legend(loc="best", fontsize=7)
        shade_perturbations(ax, perts)
    status = "coupling on" if meta["coupling"] else "coupling off"
    if meta.get("diverged"):
        status += f", DIVERGED at {meta['diverged_at_s']:.3f} s"
    fig.suptitle(f"{meta['name']} ({status})")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=_DPI)
    fig.clear()  # drop the artists now (a figure is a web of cycles the collector frees late)
    return path


def plot_subgoals(ax: Any, t: np.ndarray, err: np.ndarray, seq: dict[str, Any]) -> None:
    """The subgoal schedule: each subgoal's distance from the arm, its scheduled time (dotted),
    the time it was fed (solid) and the first time within tolerance (a dot)."""
    colours = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, sg in enumerate(seq["subgoals"]):
        c = colours[i % len(colours)]
        scale = 100.0 if sg["kind"] == "target" else 1.0
        trace(ax, t, err[:, i] * scale, color=c, lw=1.2, label=sg["label"])
        ax.axvline(sg["at_s"], color=c, ls=":", lw=1)
        if sg["fed_at_s"] is not None:
            ax.axvline(sg["fed_at_s"], color=c, lw=1)
            k0 = int(round(sg["fed_at_s"] / (t[1] - t[0]))) if len(t) > 1 else 0
            hit = np.flatnonzero(err[k0:, i] <= sg["tolerance"])
            if hit.size:
                ax.plot(t[k0 + hit[0]], err[k0 + hit[0], i] * scale, "o", color=c, ms=4)
    kinds = {sg["kind"] for sg in seq["subgoals"]}
    unit = "cm" if kinds == {"target"} else "rad" if kinds == {"goal"} else "cm | rad"
    ax.set_ylabel(f"to subgoal\n[{unit}]")
    ax.set_title(f"subgoals, mode {seq['mode']}: scheduled (dotted), fed (solid), reached (dot)",
                 fontsize=8)
    ax.legend(loc="best", fontsize=7, ncol=len(seq["subgoals"]))
