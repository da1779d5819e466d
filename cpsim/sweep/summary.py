"""Summaries of a sweep's rows: a figure (heatmap over two keys, curves over one) and text.

Values are means over the dimensions not shown (seeds and any others); runs with an error
or that diverged are left out of the means and counted in the text. Matplotlib stays here.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from cpsim.sweep.results import STATUSES
from cpsim.sweep.spec import SummarySpec, SweepSpec


def _key(v: Any) -> Any:
    return tuple(v) if isinstance(v, list) else v


def _label(v: Any) -> str:
    if isinstance(v, bool):
        return "on" if v else "off"
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def _levels(rows: Sequence[dict[str, Any]], name: str, spec: SweepSpec) -> list[Any]:
    """The values of a dimension in the sweep file's order."""
    for d in spec.dimensions:
        if d.name == name:
            return list(d.values)
    if name == "seed":
        return list(spec.seeds)
    if name == "coupling":
        seen = []
        for r in rows:
            if r["coupling"] not in seen:
                seen.append(r["coupling"])
        return sorted(seen, reverse=True)
    raise KeyError(name)


def _value(row: dict[str, Any], metric: str) -> float:
    v = row.get(metric)
    if row.get("status") != "ok" or v is None or isinstance(v, bool):
        return math.nan
    return float(v)


def _grouped(rows: Sequence[dict[str, Any]], names: Sequence[str],
             metric: str) -> dict[tuple[Any, ...], list[float]]:
    out: dict[tuple[Any, ...], list[float]] = {}
    for r in rows:
        out.setdefault(tuple(_key(r.get(n)) for n in names), []).append(_value(r, metric))
    return out


def _nanmean(vals: list[float]) -> float:
    good = [v for v in vals if not math.isnan(v)]
    return float(np.mean(good)) if good else math.nan


def write_figure(rows: Sequence[dict[str, Any]], spec: SweepSpec, path: str | Path,
                 summary: SummarySpec | None = None) -> Path | None:
    """Heatmap(s) of the metric over two keys (one panel per split value) and curves over one.

    Returns the path, or None when the sweep has nothing to plot (no varied key).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = summary or spec.summary
    if s.heatmap is None and s.curves is None:
        return None
    splits = _levels(rows, s.split, spec) if s.split else [None]
    n_heat = len(splits) if s.heatmap else 0
    n_cols = n_heat + (1 if s.curves else 0)
    fig, axes = plt.subplots(1, n_cols, figsize=(4.4 * n_cols, 4.0), squeeze=False,
                             layout="constrained")
    axes = axes[0]
    unit = s.metric.rsplit("_", 1)[-1] if "_" in s.metric else ""
    title_metric = s.metric

    if s.heatmap:
        xn, yn = s.heatmap
        xs, ys = _levels(rows, xn, spec), _levels(rows, yn, spec)
        names = [xn, yn] + ([s.split] if s.split else [])
        groups = _grouped(rows, names, s.metric)
        grids = []
        for sv in splits:
            g = np.full((len(ys), len(xs)), math.nan)
            for i, yv in enumerate(ys):
                for j, xv in enumerate(xs):
                    key = (_key(xv), _key(yv)) + ((_key(sv),) if s.split else ())
                    g[i, j] = _nanmean(groups.get(key, []))
            grids.append(g)
        finite = np.concatenate([g[np.isfinite(g)] for g in grids]) if grids else np.array([])
        vmin, vmax = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
        cmap = matplotlib.colormaps["viridis"].with_extremes(bad="lightgray")
        im = None
        for ax, sv, g in zip(axes[:n_heat], splits, grids, strict=True):
            im = ax.imshow(np.ma.masked_invalid(g), origin="lower", aspect="auto", cmap=cmap,
                           vmin=vmin, vmax=vmax)
            ax.set_xticks(range(len(xs)), [_label(v) for v in xs])
            ax.set_yticks(range(len(ys)), [_label(v) for v in ys])
            ax.set_xlabel(xn)
            if ax is axes[0]:
                ax.set_ylabel(yn)
            else:
                ax.tick_params(labelleft=False)
            ax.set_title(f"{s.split} = {_label(sv)}" if s.split else title_metric, fontsize=10)
            for i in range(len(ys)):
                for j in range(len(xs)):
                    txt = "x" if math.isnan(g[i, j]) else f"{g[i, j]:.2g}"
                    bright = not math.isnan(g[i, j]) and g[i, j] > (vmin + vmax) / 2
                    ax.text(j, i, txt, ha="center", va="center", fontsize=7,
                            color="black" if bright else "white")
        if im is not None:
            fig.colorbar(im, ax=list(axes[:n_heat]), label=f"{title_metric}", shrink=0.9)

    if s.curves:
        ax = axes[-1]
        xn = s.curves
        xs = _levels(rows, xn, spec)
        numeric = all(isinstance(v, int | float) and not isinstance(v, bool) for v in xs)
        xpos = list(xs) if numeric else list(range(len(xs)))
        names = [xn] + ([s.split] if s.split else [])
        groups = _grouped(rows, names, s.metric)
        for sv in splits:
            mean, lo, hi = [], [], []
            for xv in xs:
                vals = groups.get((_key(xv),) + ((_key(sv),) if s.split else ()), [])
                good = [v for v in vals if not math.isnan(v)]
                mean.append(float(np.mean(good)) if good else math.nan)
                lo.append(float(np.min(good)) if good else math.nan)
                hi.append(float(np.max(good)) if good else math.nan)
            label = f"{s.split} = {_label(sv)}" if s.split else None
            (line,) = ax.plot(xpos, mean, "o-", label=label)
            ax.fill_between(xpos, lo, hi, color=line.get_color(), alpha=0.15, lw=0)
        if not numeric:
            ax.set_xticks(xpos, [_label(v) for v in xs])
        others = [n for n in spec.names if n not in (xn, s.split)]
        ax.set_xlabel(xn)
        ax.set_ylabel(title_metric)
        ax.set_title("mean (band: min-max) over " + ", ".join(others), fontsize=9)
        ax.grid(alpha=0.3)
        if s.split:
            ax.legend(fontsize=8)
    fig.suptitle(f"sweep {spec.name}: {title_metric} ({len(rows)} runs)"
                 + (f" [{unit}]" if unit in ("rad", "nm", "s", "m") else ""), fontsize=11)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def text_summary(rows: Sequence[dict[str, Any]], spec: SweepSpec,
                 summary: SummarySpec | None = None) -> str:
    """A few lines: counts by status, the metric's range, its mean per split value and the
    worst run."""
    s = summary or spec.summary
    n = len(rows)
    by = {st: sum(r.get("status") == st for r in rows) for st in STATUSES}
    lines = [f"sweep {spec.name}: {n} of {spec.n_runs} runs recorded: {by['ok']} ok, "
             f"{by['diverged']} diverged, {by['failed']} failed, {by['error']} errors"]
    vals = [(_value(r, s.metric), r) for r in rows]
    good = [(v, r) for v, r in vals if not math.isnan(v)]
    if good:
        arr = np.array([v for v, _ in good])
        lines.append(f"{s.metric}: min {arr.min():.4g}, median {np.median(arr):.4g}, "
                     f"max {arr.max():.4g}")
        if s.split:
            parts = []
            for sv in _levels(rows, s.split, spec):
                sel = [v for v, r in good if _key(r.get(s.split)) == _key(sv)]
                if sel:
                    parts.append(f"{s.split} = {_label(sv)}: {np.mean(sel):.4g}")
            lines.append("mean " + s.metric + " by " + "; ".join(parts))
        worst_v, worst = max(good, key=lambda t: (t[0], -t[1]["index"]))
        what = " ".join(f"{d.name}={_label(worst.get(d.name))}" for d in spec.dimensions)
        lines.append(f"largest {s.metric}: {worst_v:.4g} at {what} seed={worst['seed']} "
                     f"coupling={_label(worst['coupling'])}")
    for r in [r for r in rows if r.get("status") != "ok"][:5]:
        lines.append(f"  {r['status']}: run {r['run_id']} (index {r['index']}): {r.get('error')}")
    return "\n".join(lines)
