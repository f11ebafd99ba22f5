"""pyvista picture of the deformed skin coloured by von Mises stress.

Debian's VTK renders off-screen only under an X server: without $DISPLAY a private Xvfb is started for the picture."""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np


def _with_display():
    if os.environ.get("DISPLAY"):
        return None
    if shutil.which("Xvfb") is None:
        raise RuntimeError("no $DISPLAY and no Xvfb: install xvfb to render pictures")
    num = 90 + os.getpid() % 500
    proc = subprocess.Popen(["Xvfb", f":{num}", "-screen", "0", "1024x768x24", "-nolisten", "tcp"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(0.5)
    os.environ["DISPLAY"] = f":{num}"
    return proc


def deformed_png(u1, vm_cells: np.ndarray, path: Path, title: str, window=None, outline=None) -> None:
    """Write ``path`` (PNG) from the P1 displacement u1 and per-cell von Mises (this rank's cells).
    2D: ``window`` = (xmax, zmin) crops the view around the needle; ``outline`` (N x 2) draws the needle."""
    import dolfinx.plot
    import pyvista

    xvfb = _with_display()
    try:
        topo, types, geom = dolfinx.plot.vtk_mesh(u1.function_space)
        grid = pyvista.UnstructuredGrid(topo, types, geom)
        disp = np.zeros((geom.shape[0], 3))
        gdim = u1.function_space.mesh.geometry.dim
        disp[:, :gdim] = u1.x.array.reshape(-1, gdim)[: geom.shape[0]]
        grid.point_data["u"] = disp
        ncell = grid.n_cells
        grid.cell_data["von Mises (MPa)"] = vm_cells[:ncell]
        warped = grid.warp_by_vector("u", factor=1.0)
        if gdim == 2 and window is not None:
            warped = warped.clip_box([-1.0, window[0], window[1], 1.0, -1.0, 1.0], invert=False)
        pl = pyvista.Plotter(off_screen=True, window_size=(900, 700))
        pl.add_mesh(warped, scalars="von Mises (MPa)", cmap="viridis", show_edges=True, edge_color="gray",
                    line_width=0.3, scalar_bar_args={"title": "von Mises (MPa)"})
        if outline is not None:
            pts = np.c_[outline, np.full(len(outline), 1e-6)]
            pl.add_mesh(pyvista.lines_from_points(pts), color="red", line_width=3)
        pl.add_text(title, font_size=9)
        if gdim == 2:
            pl.view_xy()
        else:
            pl.view_isometric()
        pl.screenshot(str(path))
        pl.close()
    finally:
        if xvfb is not None:
            xvfb.terminate()
            os.environ.pop("DISPLAY", None)
