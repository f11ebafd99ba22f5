"""Parametric, tagged gmsh meshes of the skin block, one builder per model kind.

2D (axisymmetric r-z, plane strain x-z): the rectangle [0, R] x [-H, 0]. 3D: the quarter (x, y >= 0) or half
(y >= 0) cylinder of radius R, z in [-H, 0]. The top surface is z = 0; the needle path is the axis x = y = 0.
Sizes: ``h_path`` within ``fine_radius`` of the path (from the top down to just below the deepest tip position),
growing linearly with distance to ``h_far``; optionally ``h_tip`` in the tip zone (a cylinder on the axis from the top
surface down), growing back to ``h_path`` at the same rate.

Cell tags: 10*(i+1) for layer i outside the cohesive cylinder, 10*(i+1)+1 inside it. Facet tags: :data:`FACETS`.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import dolfinx
import numpy as np
from mpi4py import MPI

from .compat import model_to_mesh

FACETS = {
    "top": 1, "bottom": 2, "lateral": 3,
    "sym_x": 4,  # plane x = 0 (2D: the axis / symmetry line) outside the cohesive cylinder
    "sym_y": 5,  # plane y = 0 outside the cohesive cylinder (3D)
    "crack_x": 6,  # plane x = 0 inside the cohesive cylinder (candidate crack faces)
    "crack_y": 7,  # plane y = 0 inside the cohesive cylinder
    "cohesive_wall": 8,  # the cohesive cylinder's wall r = Rc (interior facets)
}


def layer_tag(i: int, cohesive: bool = False) -> int:
    return 10 * (i + 1) + (1 if cohesive else 0)


@dataclass
class Model:
    """A mesh with its tags, as every later stage sees it."""

    mesh: dolfinx.mesh.Mesh
    cell_tags: dolfinx.mesh.MeshTags
    facet_tags: dolfinx.mesh.MeshTags
    kind: str  # 'axisymmetric', 'plane-strain' or '3d'
    layer_names: list[str]
    symmetry: tuple[str, ...] = field(default_factory=tuple)  # facet names with zero normal displacement
    #: whole needle / modelled part: 4 (quarter), 2 (half, and the symmetric half of a plane-strain slab), 1
    replicas: int = 1

    def layer_cells(self, i: int) -> np.ndarray:
        t = self.cell_tags
        return t.indices[(t.values == layer_tag(i)) | (t.values == layer_tag(i, True))]


def _path_depth(scene) -> float:
    m = scene.motion
    travel = m.max_travel - scene.needle.initial_gap_mm
    return min(scene.skin.depth_mm, max(travel, 0.0) + scene.needle.tip_radius_mm)


def build(scene, comm: MPI.Comm = MPI.COMM_WORLD) -> Model:
    """Build the model of ``scene`` (a validated :class:`skinfem.scene.Scene`) on ``comm``."""
    import gmsh

    own_init = not gmsh.isInitialized()
    if own_init:
        gmsh.initialize(interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("skin")
        kind = scene.skin.model
        if comm.rank == 0:
            _geometry(scene)
        # PT-Scotch partitions with threads, differently from one run to the next; one thread partitions alike
        # every time (a user's setting of SCOTCH_PTHREAD_NUMBER is kept)
        os.environ.setdefault("SCOTCH_PTHREAD_NUMBER", "1")
        msh, ct, ft = model_to_mesh(
            gmsh.model, comm, 0, gdim=2 if scene.skin.dim == 2 else 3,
            partitioner=dolfinx.mesh.create_cell_partitioner(dolfinx.mesh.GhostMode.shared_facet))
        gmsh.model.remove()
    finally:
        if own_init:
            gmsh.finalize()
    ctx = "3d" if scene.skin.dim == 3 else kind
    sym = {"axisymmetric": ("sym_x", "crack_x"), "plane-strain": ("sym_x", "crack_x"),
           "quarter": ("sym_x", "crack_x", "sym_y", "crack_y"), "half": ("sym_y", "crack_y")}[kind]
    msh.topology.create_connectivity(msh.topology.dim - 1, msh.topology.dim)
    replicas = {"axisymmetric": 1, "plane-strain": 2, "quarter": 4, "half": 2}[kind]
    return Model(msh, ct, ft, ctx, [layer.name for layer in scene.skin.layers], sym, replicas)


def export(scene, path) -> None:
    """Write the scene's gmsh mesh (with its physical groups) to ``path`` (.msh), for inspection in gmsh."""
    import gmsh

    gmsh.initialize(interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("skin")
        _geometry(scene)
        gmsh.write(str(path))
    finally:
        gmsh.finalize()


def _geometry(scene) -> None:
    import gmsh

    occ = gmsh.model.occ
    skin, coh = scene.skin, scene.cohesive
    R, H, Rc, Dc = skin.radius_mm, skin.depth_mm, coh.radius_mm, coh.depth_mm
    dim = skin.dim
    tops = np.concatenate([[0.0], -np.asarray(skin.layer_bottoms_mm)])
    pieces = []
    for i in range(len(skin.layers)):
        z1, z0 = tops[i + 1], tops[i]
        pieces += [(dim, t) for t in _block(occ, dim, skin.model, R, z1, z0)]
    cut = [(dim, t) for t in _block(occ, dim, skin.model, Rc, -Dc, 0.0)]
    occ.fragment(pieces, cut)
    occ.synchronize()

    tol = 1e-4 * R
    groups: dict[int, list[int]] = {}
    for _, tag in gmsh.model.getEntities(dim):
        com = occ.getCenterOfMass(dim, tag)
        z = com[dim - 1]
        layer = int(np.searchsorted(-tops, -z)) - 1
        rad = abs(com[0]) if dim == 2 else math.hypot(com[0], com[1])
        inside = rad < Rc and z > -Dc
        groups.setdefault(layer_tag(layer, inside), []).append(tag)
    for t, ents in groups.items():
        gmsh.model.addPhysicalGroup(dim, ents, t)

    fgroups: dict[int, list[int]] = {}
    for _, tag in gmsh.model.getEntities(dim - 1):
        xmin, ymin, zmin, xmax, ymax, zmax = gmsh.model.getBoundingBox(dim - 1, tag)
        lo, hi = (np.array([xmin, ymin, zmin]), np.array([xmax, ymax, zmax]))
        vz = dim - 1  # index of the vertical coordinate
        name = None
        if abs(hi[vz] - lo[vz]) < tol and abs(hi[vz]) < tol:
            name = "top"
        elif abs(hi[vz] - lo[vz]) < tol and abs(lo[vz] + H) < tol:
            name = "bottom"
        elif abs(hi[0]) < tol and abs(lo[0]) < tol and skin.model == "half":
            name = None  # the half model is built of two quarters: x = 0 is interior there
        elif abs(hi[0]) < tol and abs(lo[0]) < tol:
            name = "crack_x" if _inside(lo, hi, vz, Rc, Dc, tol, across=1 if dim == 3 else None) else "sym_x"
        elif dim == 3 and abs(hi[1]) < tol and abs(lo[1]) < tol:
            name = "crack_y" if _inside(lo, hi, vz, Rc, Dc, tol, across=0) else "sym_y"
        else:  # vertical wall: the lateral surface or the cohesive cylinder's wall
            rad = _wall_radius(dim, tag)
            name = "lateral" if abs(rad - R) < tol else ("cohesive_wall" if abs(rad - Rc) < tol else None)
        if name is not None:
            fgroups.setdefault(FACETS[name], []).append(tag)
    for t, ents in fgroups.items():
        gmsh.model.addPhysicalGroup(dim - 1, ents, t)

    lc = size_field(scene)

    def size(_dim, _tag, x, y, z, _lc):
        return lc(x, 0.0, -y) if dim == 2 else lc(x, y, -z)

    gmsh.model.mesh.setSizeCallback(size)
    for opt in ("Mesh.MeshSizeFromPoints", "Mesh.MeshSizeExtendFromBoundary", "Mesh.MeshSizeFromCurvature"):
        gmsh.option.setNumber(opt, 0)
    gmsh.option.setNumber("Mesh.Algorithm", 6)
    if dim == 3:
        gmsh.option.setNumber("Mesh.Algorithm3D", 10)
    gmsh.model.mesh.generate(dim)


def size_field(scene):
    """The target element size (mm) at horizontal position (x, y) (y = 0 in 2D) and ``down`` below the top
    surface (mm)."""
    m = scene.mesh
    h, hf, grow, fine = m.h_path, m.h_far, m.growth, m.fine_radius_mm
    depth = _path_depth(scene)
    ht, rt, dt = m.h_tip, m.tip_zone_radius_mm, m.tip_zone_depth_mm
    plane = scene.skin.dim == 2

    def lc(x: float, y: float, down: float) -> float:
        below = max(0.0, down - depth)
        d = math.hypot(x, below) if plane else math.sqrt(x * x + y * y + below**2)  # distance to the path
        size = min(hf, h + grow * max(0.0, d - fine))
        if ht < h:
            size = min(size, ht + grow * math.hypot(max(0.0, math.hypot(x, y) - rt), max(0.0, down - dt)))
        return size

    return lc


def _inside(lo, hi, vz, Rc, Dc, tol, across) -> bool:
    """Is a symmetry face inside the cohesive cylinder (above -Dc, and within Rc along ``across`` in 3D)?"""
    return lo[vz] >= -Dc - tol and (across is None or max(abs(hi[across]), abs(lo[across])) <= Rc + tol)


def _wall_radius(dim: int, tag: int) -> float:
    """Distance from the axis of the midpoint (in parameter space) of a boundary curve (2D) or surface (3D)."""
    import gmsh

    lo, hi = gmsh.model.getParametrizationBounds(dim - 1, tag)
    p = gmsh.model.getValue(dim - 1, tag, 0.5 * (np.asarray(lo) + np.asarray(hi)))
    return abs(p[0]) if dim == 2 else math.hypot(p[0], p[1])


def _block(occ, dim: int, model: str, radius: float, z1: float, z0: float) -> list[int]:
    """Skin slab between heights z1 < z0 of the given radius, for the model kind. The half model is made of two
    quarters, which meshes more robustly than a half cylinder."""
    if dim == 2:
        return [occ.addRectangle(0.0, z1, 0.0, radius, z0 - z1)]
    quarters = [0.0] if model == "quarter" else [0.0, 0.5 * math.pi]
    tags = []
    for angle in quarters:
        tags.append(occ.addCylinder(0.0, 0.0, z1, 0.0, 0.0, z0 - z1, radius, angle=0.5 * math.pi))
        if angle:
            occ.rotate([(3, tags[-1])], 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, angle)
    return tags
