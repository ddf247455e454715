"""The figures of a robustness study (firmware_sim/studies/robustness.py): robustness.png, and of an
optimisation (firmware_sim/studies/optimize.py): optimize.png.

Four panels, every candidate in each: P(soft) with its 95 % Wilson interval; the verdicts' shares;
P(soft) against the drawn descent velocity and against the drawn quantity that most decides the
verdict (the largest |Spearman rho| with soft, velocity aside; draws binned, each bin's Wilson
interval shaded), so that a reader sees where each gain set fails, not only how often.
"""
from __future__ import annotations

import pathlib

import numpy as np

from firmware_sim import verdicts
from firmware_sim.studies.robustness import by_candidate, wilson_interval

BINS = 10


def _binned(x: np.ndarray, soft: np.ndarray, edges: np.ndarray):
    centres, p, lo, hi = [], [], [], []
    for a, b in zip(edges[:-1], edges[1:]):
        inside = (x >= a) & (x <= b)
        n = int(inside.sum())
        if n == 0:
            continue
        k = int(soft[inside].sum())
        w = wilson_interval(k, n)
        centres.append(0.5 * (a + b))
        p.append(k / n)
        lo.append(w[0])
        hi.append(w[1])
    return np.array(centres), np.array(p), np.array(lo), np.array(hi)


def robustness_figure(summary: dict, rows: list[dict]):
    from firmware_sim.plotting import pyplot

    plt = pyplot()
    groups = by_candidate(rows)
    names = list(summary["candidates"])
    fig, axes = plt.subplots(2, 2, figsize=(12, 8.5))
    ax = axes[0, 0]
    x = np.arange(len(names))
    p = np.array([summary["candidates"][n]["p_soft"] for n in names])
    w = np.array([summary["candidates"][n]["wilson_95"] for n in names])
    ax.bar(x, p, color="tab:green", alpha=0.7, label="P(soft)")
    ax.errorbar(x, p, yerr=[p - w[:, 0], w[:, 1] - p], fmt="none", ecolor="black", capsize=6,
                label="95 % Wilson interval")
    for xi, pi in zip(x, p):
        ax.annotate(f"{pi:.3f}", (xi, pi), textcoords="offset points", xytext=(10, 4), ha="left")
    ax.set_xticks(x, names)
    ax.set_ylim(0, 1.25)
    ax.set_ylabel("P(soft)")
    ax.set_xlabel("gain set")
    ax.set_title(f"{summary['samples']} draws each, the same for every gain set")
    ax.legend(loc="upper left", ncol=2)
    ax = axes[0, 1]
    bottom = np.zeros(len(names))
    for v in [v for v in verdicts.TABLE_ORDER if v in summary["candidates"][names[0]]["verdicts"]]:
        share = np.array([summary["candidates"][n]["verdicts"][v] / max(summary["candidates"][n]["landings"], 1)
                          for n in names])
        if share.any():
            ax.bar(x, share, bottom=bottom, color=verdicts.COLOURS[v], label=v.replace("_", " "))
            bottom += share
    ax.set_xticks(x, names)
    ax.set_ylim(0, 1.0)
    ax.set_ylabel("share of landings")
    ax.set_xlabel("gain set")
    ax.set_title("verdicts")
    ax.legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize="small")
    deciding = [k for k in summary["soft_rank_correlation"] if k != "descent_velocity_mps"] or ["gravity_mps2"]
    key = deciding[0]
    rho = summary["soft_rank_correlation"].get(key, 0.0)
    log = summary["families"].get(key) == "log_uniform"
    for ax, key, label, log in ((axes[1, 0], "descent_velocity_mps", "drawn descent velocity at touchdown (m/s)", False),
                                (axes[1, 1], key, f"drawn {key}\n(the quantity that most decides: Spearman rho "
                                 f"{rho:+.2f} with soft)", log)):
        values = np.array([r[key] for r in rows])
        lo_v, hi_v = float(values.min()), float(values.max())
        if hi_v <= lo_v:
            ax.text(0.5, 0.5, f"{key} not drawn ({lo_v:g})", transform=ax.transAxes, ha="center")
            ax.set_xlabel(label)
            continue
        edges = np.geomspace(lo_v, hi_v, BINS + 1) if log else np.linspace(lo_v, hi_v, BINS + 1)
        for name in names:
            rs = groups.get(name, [])
            xs, ps, los, his = _binned(np.array([r[key] for r in rs]), np.array([bool(r["soft"]) for r in rs]), edges)
            line, = ax.plot(xs, ps, marker="o", label=name)
            ax.fill_between(xs, los, his, color=line.get_color(), alpha=0.15)
        if log:  # matplotlib's log labels: the decades, and minor ticks too where the span is under one
            ax.set_xscale("log")
        ax.set_ylim(-0.02, 1.02)
        ax.set_xlabel(label)
        ax.set_ylabel(f"P(soft) per bin ({BINS} bins)")
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize="small")
    fig.suptitle(f"Robustness: {pathlib.Path(summary['study']).name}")
    fig.tight_layout()
    return fig


def write_robustness_figures(summary: dict, rows: list[dict], outdir: pathlib.Path) -> list[pathlib.Path]:
    """robustness.png into outdir."""
    return [write_figure(robustness_figure(summary, rows), pathlib.Path(outdir) / "robustness.png")]


def optimization_figure(summary: dict):
    """P(soft) of every evaluation in order with the best so far, and the knee torque against P(soft)."""
    from firmware_sim.plotting import pyplot

    plt = pyplot()
    h = summary["history"]
    n = np.array([e["number"] for e in h])
    p = np.array([e["p_soft"] for e in h])
    knee = np.array([e["knee_torque_p95_nm"] for e in h])
    objective = np.array([e["objective"] for e in h])
    best_so_far = np.array([p[int(np.argmin(objective[:i + 1]))] for i in range(len(h))])
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8))
    ax = axes[0]
    ax.scatter(n, p, s=10, color="tab:blue", alpha=0.5, label="an evaluation")
    ax.step(n, best_so_far, where="post", color="tab:green", label="the best so far")
    ax.axhline(p[0], color="gray", ls="--", label=f"the start set: {p[0]:.3f}")
    ax.set_xlabel("evaluation")
    ax.set_ylabel(f"P(soft) on the optimiser's {summary['samples']} draws")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    ax = axes[1]
    ax.scatter(p, knee, s=10, color="tab:blue", alpha=0.5, label="an evaluation")
    b = summary["best"]
    ax.scatter([b["p_soft"]], [b["knee_torque_p95_nm"]], s=80, marker="*", color="tab:green", zorder=3,
               label="chosen")
    ax.scatter([p[0]], [knee[0]], s=60, marker="s", color="gray", zorder=3, label="start")
    ax.set_xlabel("P(soft)")
    ax.set_ylabel("knee peak torque, 95th percentile (N m)")
    ax.grid(alpha=0.3)
    ax.legend(loc="best")
    fig.suptitle(f"Optimisation: {pathlib.Path(summary['optimization']).name} ({summary['evaluations']} evaluations)")
    fig.tight_layout()
    return fig


def write_figure(fig, path: pathlib.Path) -> pathlib.Path:
    """Save and close a figure, whole or not at all (the previous one stays)."""
    from firmware_sim.plotting import save_png

    return save_png(fig, pathlib.Path(path), dpi=110)
