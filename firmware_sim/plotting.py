"""What every figure of the ground side is drawn and saved with: matplotlib without a display, a
caption and title over each, PNG files written whole or not at all."""
from __future__ import annotations

import os
import pathlib


def pyplot():
    """matplotlib.pyplot on the Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, caption: str, title: str, path: pathlib.Path) -> pathlib.Path:
    """Caption and title over the figure, laid out, saved as PNG (save_png)."""
    fig.suptitle(f"{caption}\n{title}", fontsize=10)
    fig.tight_layout()
    return save_png(fig, path, dpi=120, bbox_inches="tight")


def save_png(fig, path: pathlib.Path, **savefig) -> pathlib.Path:
    """Save and close a figure as PNG, whole or not at all (the previous one stays)."""
    partial = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        fig.savefig(partial, format="png", **savefig)
        os.replace(partial, path)
    finally:
        pyplot().close(fig)
        partial.unlink(missing_ok=True)
    return path
