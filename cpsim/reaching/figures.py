"""Figures 1-8 of seed §2-4.2 from a :class:`cpsim.reaching.experiment.Results` (matplotlib, Agg).

Each ``figN`` function writes one PNG and returns its path. Grid plots follow the paper:
a square per target whose width is proportional to the value, the source target circled;
h (to the robot's left) on the horizontal axis, v (up) on the vertical axis.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle, Rectangle  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

from cpsim.policy import Policy, fit  # noqa: E402
from cpsim.reaching.dataset import JOINTS  # noqa: E402
from cpsim.reaching.experiment import Results, predict  # noqa: E402

#: Output resolution [dots per inch].
DPI = 110
#: Colours of the four DOFs.
DOF_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red")
#: Integration step of Figs. 1-2 [s].
FIG12_DT = 1e-3
#: Hand-set weights of Figs. 1-2: a smooth bump that makes the movement reverse direction.
FIG1_G = 2.0
FIG12_DURATION_S = 3.0


def handset_policy() -> Policy:
    """A 1-DOF cp2001 policy with the paper's constants and form (time scale 1, s from 0) and
    hand-set weights."""
    t = np.linspace(0.0, 2.0, 201)
    y = FIG1_G * (10 * (t / 2) ** 3 - 15 * (t / 2) ** 4 + 6 * (t / 2) ** 5)
    pol = fit(t, y[:, None], time_scale=1.0, form="paper")
    i = np.arange(pol.n_basis)
    W = 6.0 * np.sin(np.pi * i / (pol.n_basis - 1)) * np.cos(2 * np.pi * i / (pol.n_basis - 1))
    W[0] = 0.0
    pol.weights = W[None, :]
    return pol


def states(pol: Policy, hold: tuple[float, float] | None = None) -> dict[str, np.ndarray]:
    """Integrate the policy online; ``hold`` = (t0, t1): the actual position is 0 in between,
    else it equals the plan (no coupling effect). Returns t, v, y, yd, r, s, psi (T, N)."""
    n = int(round(FIG12_DURATION_S / FIG12_DT))
    pol.reset(start=[0.0], goal=[FIG1_G])
    out = {k: np.empty(n + 1) for k in ("v", "y", "yd", "r", "s")}
    st = pol.state()
    out["v"][0], out["y"][0], out["r"][0], out["s"][0] = st[0, 0], st[1, 0], st[2, 0], st[3, 0]
    out["yd"][0] = 0.0
    y_plan = np.zeros(1)
    for k in range(1, n + 1):
        tk = (k - 1) * FIG12_DT
        ya = np.zeros(1) if hold and hold[0] <= tk < hold[1] else y_plan.copy()
        y, yd, _ = pol.step(FIG12_DT, y_actual=ya)
        y_plan = np.array(y, dtype=float)
        st = pol.state()
        out["v"][k], out["y"][k], out["r"][k], out["s"][k] = st[0, 0], y[0], st[2, 0], st[3, 0]
        out["yd"][k] = yd[0]
    out["t"] = np.arange(n + 1) * FIG12_DT
    c, sig = np.asarray(pol.centers), np.asarray(pol.widths)
    out["psi"] = np.exp(-0.5 * (out["s"][:, None] - c[None, :]) ** 2 / sig[None, :] ** 2)
    # r is normalised progress rho = r / g internally; show r in the units of g.
    out["r"] = out["r"] * FIG1_G
    return out


def _state_figure(path: Path, title: str, hold: tuple[float, float] | None) -> Path:
    pol = handset_policy()
    S = states(pol, hold)
    fig, ax = plt.subplots(3, 2, figsize=(9, 7), sharex=True)
    panels = [("y", "y (desired position)"), ("yd", "dy/dt"), ("v", "v"), ("r", "r"),
              ("s", "s"), ("psi", "basis activations Psi_i")]
    for a, (key, lab) in zip(ax.ravel(), panels, strict=True):
        a.plot(S["t"], S[key], lw=1.0)
        a.set_ylabel(lab)
        if hold:
            a.axvspan(*hold, color="0.85", zorder=0)
        a.grid(alpha=0.3)
    ax[0, 0].axhline(FIG1_G, color="k", ls=":", lw=0.8)
    for a in ax[-1]:
        a.set_xlabel("t [s]")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def fig1(out: Path) -> Path:
    return _state_figure(out / "fig1_states.png",
                         "Fig. 1: state variables, hand-set weights, g = 2, N = 25, "
                         "alpha_v=4, alpha_y=0.2, alpha_r=1.6, alpha_s=5, beta=5, b=15", None)


def fig2(out: Path) -> Path:
    return _state_figure(out / "fig2_perturbed.png",
                         "Fig. 2: actual position held at 0 from 0.6 to 1.0 s "
                         "(alpha_py = 10, alpha_pr = 1000)", (0.6, 1.0))


def _grid_axes(ax, labels: np.ndarray) -> None:
    ax.set_xlim(-52, 52)
    ax.set_ylim(-52, 52)
    ax.set_aspect("equal")
    ax.set_xticks([-40, -20, 0, 20, 40])
    ax.set_yticks([-40, -20, 0, 20, 40])
    ax.plot(labels[:, 0], labels[:, 1], "k.", ms=2)


def fig3(res: Results, out: Path) -> Path:
    """The grid and five typical trajectories (the source targets, boxed)."""
    ds, labels = res.ds, res.ds.labels_cm
    fig = plt.figure(figsize=(8, 8))
    ax = fig.add_axes((0.08, 0.08, 0.88, 0.88))
    _grid_axes(ax, labels)
    ax.set_xlabel("h [cm] (to the robot's left)")
    ax.set_ylabel("v [cm] (up)")
    ax.set_title("Fig. 3: reaching grid, five typical trajectories (SFE, SAA, HR, EB, top to "
                 "bottom)", fontsize=9)
    lo = np.array([min(tr.y[:, j].min() for tr in ds.trials) for j in range(4)])
    hi = np.array([max(tr.y[:, j].max() for tr in ds.trials) for j in range(4)])
    for lab in res.cfg.sources_cm:
        i = ds.target_index(lab)
        ax.add_patch(Rectangle((lab[0] - 10, lab[1] - 10), 20, 20, fill=False, lw=1.2))
        tr = next(t for t in ds.by_target(i) if t.rep == res.cfg.source_rep)
        x0, y0 = ax.transData.transform((lab[0] - 9, lab[1] - 9))
        x1, y1 = ax.transData.transform((lab[0] + 9, lab[1] + 9))
        inv = fig.transFigure.inverted()
        (fx0, fy0), (fx1, fy1) = inv.transform((x0, y0)), inv.transform((x1, y1))
        h = (fy1 - fy0) / 4
        for j in range(4):
            sub = fig.add_axes((fx0, fy1 - (j + 1) * h, fx1 - fx0, h))
            sub.plot(tr.t, tr.y[:, j], color=DOF_COLOURS[j], lw=0.9)
            sub.set_ylim(lo[j], hi[j])
            sub.set_xticks([])
            sub.set_yticks([])
            sub.patch.set_alpha(0.6)
    fig.savefig(out / "fig3_grid.png", dpi=DPI)
    plt.close(fig)
    return out / "fig3_grid.png"


def fig4(res: Results, out: Path) -> Path:
    """Recorded (dotted) and fitted (continuous) angles of the reach to <0, 0>."""
    ds = res.ds
    k = next(n for n, tr in enumerate(ds.trials)
             if tr.target_index == ds.target_index((0.0, 0.0)) and tr.rep == res.cfg.source_rep)
    tr, pol = ds.trials[k], res.policies[k]
    y_hat = predict(pol, tr)
    fig, ax = plt.subplots(4, 1, figsize=(6, 7), sharex=True)
    for j in range(4):
        ax[j].plot(tr.t, tr.y[:, j], ":", color="k", lw=1.5, label="recorded")
        ax[j].plot(tr.t, y_hat[:, j], "-", color=DOF_COLOURS[j], lw=1.0, label="fitted")
        ax[j].set_ylabel(f"{JOINTS[j][2:]} [rad]")
        ax[j].grid(alpha=0.3)
    ax[0].legend(fontsize=8)
    ax[-1].set_xlabel("t [s]")
    fig.suptitle(f"Fig. 4: fit of the reach to <0,0> (rep {tr.rep}), NRMSE per DOF "
                 + ", ".join(f"{e:.3f}" for e in res.fit_nrmse[k]), fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "fig4_fit.png", dpi=DPI)
    plt.close(fig)
    return out / "fig4_fit.png"


def _square_grid(ax, labels, values, source, scale, signed=False) -> None:
    _grid_axes(ax, labels)
    for (h, v), val in zip(labels, values, strict=True):
        if not np.isfinite(val):
            continue
        w = 18.0 * min(1.0, abs(val) / scale)
        face = ("k" if val >= 0 else "w") if signed else "0.3"
        ax.add_patch(Rectangle((h - w / 2, v - w / 2), w, w, facecolor=face, edgecolor="k",
                               lw=0.6))
    ax.add_patch(Circle(source, 12, fill=False, color="tab:red", lw=1.2))
    ax.tick_params(labelsize=7)


def fig5(res: Results, out: Path) -> Path:
    """Prediction-error grid of the five source policies."""
    labels = res.ds.labels_cm
    scale = float(np.nanmax(res.prediction))
    fig, ax = plt.subplots(1, 5, figsize=(15, 3.6))
    for a, lab in enumerate(res.cfg.sources_cm):
        _square_grid(ax[a], labels, res.prediction[a], lab, scale)
        ax[a].set_title(f"policy fitted at <{lab[0]:g},{lab[1]:g}>", fontsize=9)
    fig.suptitle(f"Fig. 5: velocity prediction error (square width proportional, largest = "
                 f"{scale:.3g})", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "fig5_prediction.png", dpi=DPI)
    plt.close(fig)
    return out / "fig5_prediction.png"


def fig6(res: Results, out: Path, source=(-20.0, -20.0), target=(-20.0, 0.0)) -> Path:
    """Prediction of the reach to <-20,0> by the policy fitted at <-20,-20>."""
    ds = res.ds
    k = next(n for n, tr in enumerate(ds.trials)
             if tr.target_index == ds.target_index(source) and tr.rep == res.cfg.source_rep)
    tr = next(t for t in ds.by_target(ds.target_index(target)) if t.rep == 0)
    y_hat = predict(res.policies[k], tr)
    fig, ax = plt.subplots(4, 1, figsize=(6, 7), sharex=True)
    for j in range(4):
        ax[j].plot(tr.t, tr.y[:, j], ":", color="k", lw=1.5, label=f"recorded <{target[0]:g},"
                   f"{target[1]:g}>")
        ax[j].plot(tr.t, y_hat[:, j], "-", color=DOF_COLOURS[j], lw=1.0,
                   label=f"predicted by the policy of <{source[0]:g},{source[1]:g}>")
        ax[j].set_ylabel(f"{JOINTS[j][2:]} [rad]")
        ax[j].grid(alpha=0.3)
    ax[0].legend(fontsize=7)
    ax[-1].set_xlabel("t [s]")
    fig.suptitle("Fig. 6: recorded vs predicted (new goals only)", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "fig6_predicted.png", dpi=DPI)
    plt.close(fig)
    return out / "fig6_predicted.png"


def fig7(res: Results, out: Path) -> Path:
    """Averaged weight correlations (black positive, white negative)."""
    labels, ds = res.ds.labels_cm, res.ds
    fig, ax = plt.subplots(1, 5, figsize=(15, 3.6))
    for a, lab in enumerate(res.cfg.sources_cm):
        i = ds.target_index(lab)
        _square_grid(ax[a], labels, res.correlation[i], lab, 1.0, signed=True)
        ax[a].set_title(f"vs <{lab[0]:g},{lab[1]:g}>", fontsize=9)
    fig.suptitle("Fig. 7: averaged correlation of the weights (width proportional to |corr|, "
                 "black > 0, white < 0)", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "fig7_correlation.png", dpi=DPI)
    plt.close(fig)
    return out / "fig7_correlation.png"


def fig8(res: Results, out: Path) -> Path | None:
    """Physical replay: final hand error per target (the humanoid driven by one policy)."""
    if not res.physical:
        return None
    rows = res.physical["per_target"]
    labels = np.array([r["target_cm"] for r in rows], float)
    err = np.array([r["hand_final_error_m"] for r in rows], float) * 100
    fig, ax = plt.subplots(figsize=(5, 5))
    _square_grid(ax, labels, err, tuple(res.physical["source_cm"]), float(np.nanmax(err)))
    for (h, v), e in zip(labels, err, strict=True):
        ax.text(h, v - 14, f"{e:.1f}", ha="center", fontsize=7)
    ax.set_title("Fig. 8: humanoid replay, final hand error [cm]\n(policy fitted at <"
                 f"{res.physical['source_cm'][0]:g},{res.physical['source_cm'][1]:g}>, goals "
                 "by IK)", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "fig8_physical.png", dpi=DPI)
    plt.close(fig)
    return out / "fig8_physical.png"


def all_figures(res: Results, out: str | Path) -> dict[str, Path]:
    """Write every figure into ``out``; returns name -> path."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"fig1": fig1(out), "fig2": fig2(out), "fig3": fig3(res, out), "fig4": fig4(res, out),
             "fig5": fig5(res, out), "fig6": fig6(res, out), "fig7": fig7(res, out)}
    p8 = fig8(res, out)
    if p8 is not None:
        paths["fig8"] = p8
    return paths


def seed_plots(over: dict, out: str | Path) -> dict[str, Path]:
    """One small plot per finding of ``over`` (the report's over_seeds block): its value per
    dataset seed, the reference as a line, the paper's side of it shaded, the median dashed."""
    from cpsim.reaching.stats import FINDINGS

    out = Path(out)
    rows = over["per_seed"]
    paths: dict[str, Path] = {}
    for f in FINDINGS:
        summ = over.get(f.key)
        if summ is None:
            continue
        seeds = [r["seed"] for r in rows if r.get(f.key) is not None]
        vals = np.array([r[f.key] for r in rows if r.get(f.key) is not None], float)
        ref = summ["reference"]
        fig, ax = plt.subplots(figsize=(4.2, 2.2))
        lo = min(vals.min(), ref) - 0.1 * (np.ptp(vals) + abs(ref) * 0.1 + 1e-9)
        hi = max(vals.max(), ref) + 0.1 * (np.ptp(vals) + abs(ref) * 0.1 + 1e-9)
        if f.side == "below":
            ax.axhspan(lo, ref, color="tab:green", alpha=0.15, lw=0)
        else:
            ax.axhspan(ref, hi, color="tab:green", alpha=0.15, lw=0)
        ax.axhline(ref, color="k", lw=0.8)
        ax.axhline(summ["median"], color="tab:blue", ls="--", lw=0.8)
        agree = vals < ref if f.side == "below" else vals > ref
        ax.plot(np.array(seeds)[agree], vals[agree], "o", color="tab:blue", ms=3.5)
        ax.plot(np.array(seeds)[~agree], vals[~agree], "x", color="tab:red", ms=4.5)
        ax.set_ylim(lo, hi)
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_xlabel("dataset seed", fontsize=7)
        ax.tick_params(labelsize=7)
        ax.set_title(f"{f.key}\nmedian {summ['median']:.2f} (95 % CI {summ['ci95'][0]:.2f}-"
                     f"{summ['ci95'][1]:.2f}), {summ['n_agreeing']}/{len(vals)} on the paper's "
                     "side (shaded)", fontsize=6.5)
        fig.tight_layout()
        p = out / f"seeds_{f.key}.png"
        fig.savefig(p, dpi=DPI)
        plt.close(fig)
        paths[f"seeds_{f.key}"] = p
    return paths
