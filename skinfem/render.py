"""Pictures of the deformed skin coloured by von Mises stress: a cross-section through the needle axis (matplotlib)
and a 3D view (pyvista). Each rank gives its own cells; rank 0 draws them all.

Debian's VTK renders off-screen only under an X server: without $DISPLAY a private Xvfb is started for the picture."""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from dataclasses import dataclass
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


@dataclass
class Cells:
    """Linear cells of the deformed skin for a 3D view: ``points`` (m, 3) current positions (mm), ``cells`` (n, k)
    indices into them, ``vtk_type`` (5 triangles, 10 tetrahedra) and ``vm`` (n,) von Mises stress (MPa)."""

    points: np.ndarray
    cells: np.ndarray
    vtk_type: int
    vm: np.ndarray


@dataclass
class Section:
    """Triangles of a cross-section: ``xy`` (n, 3, 2) current (r or x, z) of their corners (mm), ``vertices`` (n, 3)
    global vertex numbers (two triangles of different layers sharing an edge draw a layer boundary), ``vm`` (n,)
    von Mises stress of their cell (MPa) and ``layer`` (n,) its layer index."""

    xy: np.ndarray
    vertices: np.ndarray
    vm: np.ndarray
    layer: np.ndarray


def _positions(u1) -> np.ndarray:
    """(n, 3) current positions (mm) of this rank's nodes (ghosts included) of the P1 displacement ``u1``."""
    V = u1.function_space
    gdim = V.mesh.geometry.dim
    x = V.tabulate_dof_coordinates()
    x[:, :gdim] += u1.x.array.reshape(-1, gdim)
    return x


def owned_cells(u1, vm_cells: np.ndarray) -> Cells:
    """This rank's cells (owned, not ghosts) with the P1 displacement ``u1`` added to their points."""
    V = u1.function_space
    tdim = V.mesh.topology.dim
    ncell = V.mesh.topology.index_map(tdim).size_local
    return Cells(_positions(u1), np.asarray(V.dofmap.list[:ncell]), 10 if tdim == 3 else 5,
                 np.asarray(vm_cells[:ncell]))


def section(u1, vm_cells: np.ndarray, layer_of_cell: np.ndarray, alive: np.ndarray | None = None,
            plane_facets: np.ndarray | None = None) -> Section:
    """This rank's part of the cross-section through the needle axis: a 2D mesh's own cells, a 3D mesh's boundary
    facets ``plane_facets`` on the plane y = 0 (with their cell's stress and layer); eroded cells (``alive``
    False) left out. ``u1``: a P1 displacement."""
    V = u1.function_space
    msh = V.mesh
    gdim, tdim = msh.geometry.dim, msh.topology.dim
    x = _positions(u1)
    ncell = msh.topology.index_map(tdim).size_local
    if gdim == 2:
        tris, cells = np.asarray(V.dofmap.list[:ncell]), np.arange(ncell)
        xy = x[:, [0, 1]]
    else:
        msh.topology.create_connectivity(tdim - 1, tdim)
        msh.topology.create_connectivity(tdim, tdim - 1)
        f2c, c2f = msh.topology.connectivity(tdim - 1, tdim), msh.topology.connectivity(tdim, tdim - 1)
        layout = V.dofmap.dof_layout
        tris_l, cells_l = [], []
        for f in np.asarray(plane_facets if plane_facets is not None else [], dtype=np.int32):
            c = int(f2c.links(f)[0])
            local = int(np.flatnonzero(c2f.links(c) == f)[0])
            tris_l.append(V.dofmap.cell_dofs(c)[layout.entity_closure_dofs(tdim - 1, local)])
            cells_l.append(c)
        tris, cells = np.array(tris_l, dtype=np.int64).reshape(-1, 3), np.array(cells_l, dtype=np.int64)
        xy = x[:, [0, 2]]
    keep = cells < ncell  # each triangle drawn once: by the rank that owns its cell
    if alive is not None:
        keep &= alive[cells]
    tris, cells = tris[keep], cells[keep]
    ids = V.dofmap.index_map.local_to_global(tris.ravel().astype(np.int32)).reshape(-1, 3)
    return Section(xy[tris], ids, np.asarray(vm_cells[cells]), np.asarray(layer_of_cell[cells]))


def gather_cells(comm, part: Cells) -> Cells | None:
    """Every rank's cells on rank 0 (None elsewhere); the points of each rank are kept apart (no merging)."""
    parts = comm.gather(part, root=0)
    if parts is None:
        return None
    offsets = np.cumsum([0] + [len(p.points) for p in parts[:-1]])
    return Cells(np.concatenate([p.points for p in parts]),
                 np.concatenate([p.cells + o for p, o in zip(parts, offsets)]), part.vtk_type,
                 np.concatenate([p.vm for p in parts]))


def gather_section(comm, part: Section) -> Section | None:
    """Every rank's part of the cross-section on rank 0 (None elsewhere)."""
    parts = comm.gather(part, root=0)
    if parts is None:
        return None
    return Section(*(np.concatenate([getattr(p, k) for p in parts]) for k in ("xy", "vertices", "vm", "layer")))


def deformed_png(cells: Cells, path: Path, title: str, window=None, outline=None, mirrors: tuple = ()) -> None:
    """Write ``path`` (PNG) of the deformed cells coloured by von Mises stress (MPa). 2D: ``window`` = (xmax, zmin)
    crops the view around the needle; ``outline`` (N x 2) draws the needle. ``mirrors``: normals of the symmetry
    planes through the axis to reflect the model in (a quarter: x and y), so the picture shows the whole skin."""
    import pyvista

    xvfb = _with_display()
    try:
        k = cells.cells.shape[1]
        topo = np.c_[np.full(len(cells.cells), k), cells.cells].ravel()
        grid = pyvista.UnstructuredGrid(topo, np.full(len(cells.cells), cells.vtk_type, dtype=np.uint8),
                                        cells.points)
        grid.cell_data["von Mises (MPa)"] = cells.vm
        shown = grid
        gdim = 3 if cells.vtk_type == 10 else 2
        for normal in mirrors:  # the whole skin from the modelled part
            shown = shown.merge(shown.reflect(normal, point=(0.0, 0.0, 0.0)))
        if gdim == 2 and window is not None:
            shown = shown.clip_box([-1.0, window[0], window[1], 1.0, -1.0, 1.0], invert=False)
        pl = pyvista.Plotter(off_screen=True, window_size=(900, 700))
        pl.add_mesh(shown, scalars="von Mises (MPa)", cmap="viridis", show_edges=True, edge_color="gray",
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


def cross_section_png(sec: Section, path: Path, title: str, window: tuple[float, float],
                      outline: np.ndarray | None = None) -> None:
    """The deformed skin as a full cross-section through the needle axis, mirrored about it: each triangle of
    ``sec`` coloured by its von Mises stress (MPa), the layer boundaries drawn, axes in um with a scale bar, the
    needle's outline over it. ``window`` = (half-width, depth) in mm."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection, PolyCollection
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

    order = np.lexsort((sec.xy[:, :, 1].mean(axis=1), sec.xy[:, :, 0].mean(axis=1)))  # drawn in one order
    xy, ids, vm, layers = sec.xy[order], sec.vertices[order], sec.vm[order], sec.layer[order]  # on any ranks
    fig, ax = plt.subplots(figsize=(7.0, 4.6), dpi=130)
    polys = [xy * np.array([sign, 1.0]) * 1e3 for sign in (1.0, -1.0)]  # the model's half and its mirror image
    coll = PolyCollection(np.concatenate(polys), array=np.r_[vm, vm], cmap="viridis", edgecolors="face",
                          linewidths=0.2)
    ax.add_collection(coll)
    fig.colorbar(coll, ax=ax, label="von Mises stress (MPa)", shrink=0.85)
    edges: dict = {}  # edge (two global vertices) -> (its ends' positions, the layers of its triangles)
    for t, p, layer in zip(ids, xy, layers):
        for a, b in ((0, 1), (1, 2), (2, 0)):
            key = (min(t[a], t[b]), max(t[a], t[b]))
            edges.setdefault(key, (p[[a, b]], set()))[1].add(int(layer))
    segments = [ends * np.array([sign, 1.0]) * 1e3 for ends, held in edges.values() if len(held) > 1
                for sign in (1.0, -1.0)]
    if segments:
        ax.add_collection(LineCollection(segments, colors="white", linewidths=0.8, label="layer boundary"))
    if outline is not None:
        for sign in (1.0, -1.0):
            ax.plot(sign * outline[:, 0] * 1e3, outline[:, 1] * 1e3, color="red", lw=1.5)
    half, depth = window
    ax.set_xlim(-half * 1e3, half * 1e3)
    ax.set_ylim(-depth * 1e3, 0.25 * depth * 1e3)
    ax.set_aspect("equal")
    ax.set_xlabel("distance from the needle axis (um)")
    ax.set_ylabel("height above the undeformed surface (um)")
    bar = 10 ** np.floor(np.log10(half * 1e3 / 2))
    ax.add_artist(AnchoredSizeBar(ax.transData, bar, f"{bar:g} um", "lower left", pad=0.4, color="white",
                                  frameon=False, size_vertical=bar / 25))
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
