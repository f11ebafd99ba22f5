"""Figures and tables of results: matplotlib off-screen and markdown, with no finite-element import (the command line
and the studies use them without loading dolfinx)."""

from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path


@contextmanager
def figure(path: Path, title: str, panels: int = 1, size: tuple[float, float] = (5.5, 3.6)):
    """A matplotlib figure (off-screen) of ``panels`` axes side by side, yielded as one axis or a list; on exit
    every axis gets a grid and its legend (if labelled), the figure its title, and it is written to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, panels, figsize=size, dpi=120, squeeze=False)
    axes = list(axes[0])
    try:
        yield axes if panels > 1 else axes[0]
        for ax in axes:
            ax.grid(alpha=0.3, which="both")
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=7)
        if panels > 1:
            fig.suptitle(title, fontsize=9)
        else:
            axes[0].set_title(title, fontsize=9)
        fig.tight_layout()
        from mpi4py import MPI

        if MPI.COMM_WORLD.rank == 0:  # one writer under mpirun
            fig.savefig(path)
    finally:
        plt.close(fig)


def markdown_table(table: list[dict]) -> str:
    """Rows of dicts as a markdown table (every key that appears, floats to 4 significant digits; a text's line
    breaks become spaces and its bars are escaped, so that a multi-line message stays in its cell)."""
    keys = list(dict.fromkeys(k for row in table for k in row))

    def fmt(v):
        return f"{v:.4g}" if isinstance(v, float) else " ".join(str(v).split()).replace("|", "\\|")

    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    return "\n".join(lines + ["| " + " | ".join(fmt(row.get(k, "")) for k in keys) + " |" for row in table])
