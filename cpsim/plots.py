"""Figures of a run: plan against actual per driven joint, the phase (r, s), the torques.

Perturbation windows are shaded as in the paper's Fig. 2. Matplotlib stays in this module.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from cpsim.kinds import KINDS  # noqa: E402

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


def plot_run(log: dict[str, np.ndarray], meta: dict[str, Any], path: str | Path) -> Path:
    """Write the run's figure (PNG) and return its path."""
    t = log["t"]
    driven, joints = meta["driven"], meta["joints"]
    didx = [joints.index(j) for j in driven]
    n = len(driven)
    fig, axes = plt.subplots(n + 2, 1, figsize=(9, 1.7 * (n + 2) + 0.8), sharex=True)
    perts = meta["perturbations"]
    for i, (ax, name) in enumerate(zip(axes[:n], driven, strict=True)):
        ax.plot(t, log["plan_y"][:, i], color="tab:blue", lw=1.6, label="plan y")
        ax.plot(t, log["q"][:, didx[i]], color="k", lw=1.0, ls="--", label="actual q")
        ax.plot(t, log["goal"][:, i], color="tab:green", lw=0.8, ls=":", label="goal g")
        ax.set_ylabel(f"{name}\n[rad]")
        shade_perturbations(ax, perts, label=(i == 0))
        if i == 0:
            ax.legend(loc="best", fontsize=7, ncol=4)
    ax = axes[n]
    ax.plot(t, log["phase_r"], color="tab:blue", lw=1)
    ax.plot(t, log["phase_s"], color="tab:orange", lw=1)
    ax.plot([], [], color="tab:blue", label="r (progress)")
    ax.plot([], [], color="tab:orange", label="s (basis phase)")
    ax.set_ylabel("phase")
    ax.legend(loc="best", fontsize=7)
    shade_perturbations(ax, perts)
    ax = axes[n + 1]
    for i, name in enumerate(driven):
        ax.plot(t, log["tau"][:, didx[i]], lw=1, label=name)
    ax.set_ylabel("torque\n[N m]")
    ax.set_xlabel("time [s]")
    ax.legend(loc="best", fontsize=7, ncol=min(n, 4))
    shade_perturbations(ax, perts)
    status = "coupling on" if meta["coupling"] else "coupling off"
    if meta.get("diverged"):
        status += f", DIVERGED at {meta['diverged_at_s']:.3f} s"
    fig.suptitle(f"{meta['name']} ({status})")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
