"""Figures of the character experiment: confusion matrices and letters drawn by their policies."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from cpsim.characters.experiment import Results, rollout_at  # noqa: E402

#: Output resolution [dots per inch].
DPI = 110
#: Samples per letter drawn in the letters figure.
DRAWN_PER_LETTER = 3
KIND_COLOURS = {"cp2001": "tab:red", "dmp": "tab:blue"}


def confusion_figure(res: Results, out: Path) -> Path:
    """One confusion matrix per kind (rows: true letter, columns: predicted, last: refused)."""
    letters = list(res.cs.letters)
    kinds = list(res.kinds)
    fig, axes = plt.subplots(1, len(kinds), figsize=(6.2 * len(kinds), 6), squeeze=False)
    for ax, kind in zip(axes[0], kinds, strict=True):
        kr = res.kinds[kind]
        M = kr.confusion.astype(float)
        per_row = np.maximum(M.sum(axis=1, keepdims=True), 1)
        ax.imshow(M / per_row, cmap="Greys", vmin=0, vmax=1)
        for i, j in zip(*np.nonzero(M), strict=True):
            if i != j:
                ax.text(j, i, f"{int(M[i, j])}", ha="center", va="center", fontsize=6,
                        color="tab:red")
        ax.set_xticks(range(len(letters) + 1), [*letters, "refused"], fontsize=6, rotation=90)
        ax.set_yticks(range(len(letters)), letters, fontsize=6)
        ax.set_xlabel("predicted")
        ax.set_ylabel("drawn")
        acc = float((kr.predicted["forcing"] == res.cs.labels()).mean())
        ax.set_title(f"{kind}: leave-one-out accuracy {acc:.3f}\n(red: count of errors)",
                     fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    p = out / "confusion.png"
    fig.savefig(p, dpi=DPI)
    plt.close(fig)
    return p


def letters_figure(res: Results, kind: str, out: Path) -> Path:
    """Each letter: the first samples as recorded (grey) and drawn by their fitted policies."""
    cs = res.cs
    kr = res.kinds[kind]
    n = len(cs.letters)
    cols = min(n, 9)
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(1.5 * cols, 1.7 * rows), squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for li, letter in enumerate(cs.letters):
        ax = axes.ravel()[li]
        idx = [k for k, s in enumerate(cs.samples) if s.letter == letter][:DRAWN_PER_LETTER]
        x_next = 0.0
        for k in idx:
            t, y = res.prepared[k]
            off = np.array([x_next - y[:, 0].min(), -y[0, 1]])
            x_next += float(np.ptp(y[:, 0])) + 8.0
            ax.plot(*(y + off).T, color="0.75", lw=2.2)
            pol = kr.policies[k]
            if pol is not None:
                ax.plot(*(rollout_at(pol, t, y) + off).T, color=KIND_COLOURS.get(kind, "k"),
                        lw=0.8)
            else:
                ax.text(*(y[0] + off), "refused", fontsize=5, color="k")
        worst = np.nanmax(kr.nrmse[[k for k, s in enumerate(cs.samples) if s.letter == letter]])
        ax.set_title(f"{letter}  worst {100 * worst:.1f} %", fontsize=7)
        ax.set_aspect("equal")
    fig.suptitle(f"Letters drawn by their fitted {kind} policies (colour) over the demos (grey);"
                 " worst: largest RMS/range of the letter's samples", fontsize=8)
    fig.tight_layout()
    p = out / f"letters_{kind}.png"
    fig.savefig(p, dpi=DPI)
    plt.close(fig)
    return p


def all_figures(res: Results, out: str | Path) -> dict[str, Path]:
    out = Path(out)
    figs = {"confusion": confusion_figure(res, out)}
    for kind in res.kinds:
        figs[f"letters_{kind}"] = letters_figure(res, kind, out)
    return figs
