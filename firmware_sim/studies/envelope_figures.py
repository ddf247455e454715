"""The tripod envelope's figure (the tripod's Figure 3): each point's verdict over the two swept
release parameters."""
from __future__ import annotations

import pathlib

from firmware_sim import verdicts
from firmware_sim.plotting import pyplot, save_figure
from firmware_sim.tripod.scenario import direction_text


VERDICT_STYLE = {name: (verdicts.BY_NAME[name].colour, verdicts.BY_NAME[name].marker) for name in verdicts.TRIPOD}


def envelope_map(rows: list[dict], env):
    """The tripod's Figure 3: each point's verdict over the two swept parameters; soft drawn on top."""
    from firmware_sim.studies.envelope import AXIS_LABELS

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 5.5))
    for verdict, (color, marker) in VERDICT_STYLE.items():
        pts = [r for r in rows if r["verdict"] == verdict]
        if pts:
            ax.scatter([r["x"] for r in pts], [r["y"] for r in pts], c=color, marker=marker, s=60,
                       zorder=4 if verdict == "soft" else 3, label=f"{verdict} ({len(pts)})")
    ax.set_xlabel(AXIS_LABELS[env.config.x.key])
    ax.set_ylabel(AXIS_LABELS[env.config.y.key])
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), title="verdict (points)")
    base = env.base
    tilted = "tilt_deg" in (env.config.x.key, env.config.y.key) or base.scenario.initial.tilt_deg > 0.0
    ax.set_title(f"{env.path.stem}: {base.name}, gains {pathlib.Path(base.scenario.gains).name}"
                 + (f", tilted toward {direction_text(base.scenario.initial.tilt_toward)}" if tilted else ", level"), fontsize=9)
    return fig


def write_envelope_figures(rows: list[dict], env, outdir: pathlib.Path) -> list[pathlib.Path]:
    return [save_figure(envelope_map(rows, env), "Tripod landing envelope (the counterpart of Figure 3)",
                  f"{len(rows)} landings", outdir / "envelope.png")]
