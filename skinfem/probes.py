"""The skin's nodes seen from the needle: signed gaps, the deepest penetration, where the deformed surface leaves
the needle and what material is under the tip (lengths in mm, heights z <= 0 below the undeformed surface).

The nodes are the displacement's dof nodes. With a consumed core only the nodes that a living cell holds are skin:
the nodes only eroded cells hold are kept by a weak spring and drift (:mod:`skinfem.erosion`)."""

from __future__ import annotations

import dolfinx
import numpy as np

from .mesh import FACETS, Model
from .needle import NUMPY, signed_distance


class NodeProbe:
    """Measures on the dof nodes of ``V`` (displacement, P1 or P2) against the needle ``shape`` whose apex is at
    height ``tip`` (a Constant, mm). ``h_path``: the mesh size on the path (mm), the tolerance of "free of the
    needle"; ``tip_radius``: the needle's tip radius (mm), the width of "under the tip"."""

    def __init__(self, V: dolfinx.fem.FunctionSpace, model: Model, shape, tip: dolfinx.fem.Constant, erosion,
                 h_path: float, tip_radius: float):
        self.V, self.model, self.shape, self.tip, self.erosion = V, model, shape, tip, erosion
        self.gdim = model.mesh.geometry.dim
        self.h_path, self.tip_radius = h_path, tip_radius
        self.X = V.tabulate_dof_coordinates()[:, : self.gdim]  # reference positions (mm) of every local dof node
        fdim = model.mesh.topology.dim - 1
        self.top = dolfinx.fem.locate_dofs_topological(V, fdim, model.facet_tags.find(FACETS["top"]))
        self.nown = V.dofmap.index_map.size_local
        self._flags = dolfinx.la.vector(V.dofmap.index_map, 1)  # a per-node flag carried between ranks

    def gaps(self, X: np.ndarray, nodes: np.ndarray, u) -> np.ndarray:
        """Signed distance (mm) from the needle of the nodes ``nodes`` (reference coordinates X, one row each)
        displaced by u."""
        x = (X + u.x.array.reshape(-1, self.gdim)[nodes]).T
        return signed_distance(self.shape, x, float(self.tip.value), self.model.kind, ops=NUMPY)

    def held(self) -> np.ndarray | None:
        """Whether a living cell holds each of this rank's dof nodes (local, then ghost); None without erosion."""
        if self.erosion is None:
            return None
        held = np.zeros(self.X.shape[0], dtype=bool)
        held[self.V.dofmap.list[self.erosion.living_cells()].ravel()] = True
        return self._on_any_rank(held)

    def touchable(self) -> np.ndarray | None:
        """Whether the needle's contact can act on each of this rank's dof nodes (local, then ghost): with a
        consumed core, the nodes on a living cell's top facet and every node of a living cell next to the hole (the
        faces the contact integrates over, :meth:`skinfem.problem.Problem.on_surface`); None without erosion (the
        contact's surfaces are fixed). A node inside a living body (one a folded cell lets into the needle) is not:
        no pressure reaches it until a cell beside it goes."""
        held = self.held()
        if held is None:
            return None
        assert self.erosion is not None
        touch = np.zeros(self.X.shape[0], dtype=bool)
        touch[self.top] = held[self.top]
        touch[self.V.dofmap.list[self.erosion.cells_next_to_hole()].ravel()] = True
        return self._on_any_rank(touch)

    def _on_any_rank(self, flags: np.ndarray) -> np.ndarray:
        """``flags`` (one per local, then ghost, dof node) made true on every rank where any rank has it true: the
        rank owning a node on the partition's edge need not hold every cell around it (a cell that only touches
        its cells at that node is on another rank alone), so a node-from-cells flag is its ranks' union."""
        self._flags.array[:] = flags
        self._flags.scatter_reverse(dolfinx.la.InsertMode.add)
        self._flags.scatter_forward()
        return self._flags.array > 0.5

    def all_gaps(self, w) -> tuple[np.ndarray, np.ndarray | None]:
        """(signed distance (mm) from the needle of every local dof node displaced by w, whether the contact can act
        on each (:meth:`touchable`; None without erosion))."""
        return self.gaps(self.X, np.arange(self.X.shape[0]), w), self.touchable()

    def deepest(self, u) -> tuple[float, np.ndarray | None]:
        """(largest penetration (mm) of the top-surface nodes into the needle, 0 if none; with a consumed core, of
        every node of a living cell; that node's reference position (mm), None if no rank has one) over all
        ranks."""
        nodes, X = self.top, self.X[self.top]
        held = self.held()
        if held is not None:  # the living cells' nodes: the hole's walls, not the eroded cells' top
            nodes = np.flatnonzero(held[: self.nown]).astype(nodes.dtype)
            X = self.X[nodes]
        g = self.gaps(X, nodes, u)
        i = int(np.argmin(g)) if g.size else -1
        found = self.model.mesh.comm.allgather((float(-g[i]), X[i]) if g.size else (-np.inf, None))
        pen, where = max(found, key=lambda f: f[0])
        return max(0.0, pen), where

    def penetration(self, u) -> float:
        """The largest penetration (mm) of :meth:`deepest`."""
        return self.deepest(u)[0]

    def surface_and_tip(self, u) -> tuple[float, float]:
        """(height (mm, <= 0 when pushed down) of the skin's deformed surface where it leaves the needle: the
        top-surface node nearest the axis that the needle does not touch; reference depth (mm) of the material
        point just below the tip, in the current configuration) over all ranks. With a consumed core, of the nodes
        living cells hold."""
        top, top_X = self.top, self.X[self.top]
        held = self.held()
        if held is not None:
            top, top_X = top[held[top]], top_X[held[top]]
        g = self.gaps(top_X, top, u)
        x = top_X + u.x.array.reshape(-1, self.gdim)[top]
        free = g > 0.05 * self.h_path
        r = np.linalg.norm(x[:, :-1], axis=1)
        rim = (float(r[free].min()), float(x[free][np.argmin(r[free]), -1])) if free.any() else (np.inf, 0.0)
        X = self.X[: self.nown]
        cur = X + u.x.array.reshape(-1, self.gdim)[: X.shape[0]]
        tip = float(self.tip.value)
        # the material just below the tip: the highest node under it within half a tip radius of the axis, where it
        # is now (an opened crack's faces have moved aside)
        near = (np.linalg.norm(cur[:, :-1], axis=1) < 0.5 * self.tip_radius) & (cur[:, -1] < tip)
        if held is not None:
            near &= held[: X.shape[0]]
        if near.any():
            k = int(np.argmax(np.where(near, cur[:, -1], -np.inf)))
            under = (float(cur[k, -1]), float(-X[k, -1]))
        else:
            under = (-np.inf, np.inf)
        comm = self.model.mesh.comm
        rim_height = min(comm.allgather(rim))[1]
        depth = max(comm.allgather(under))[1]
        return rim_height, depth
