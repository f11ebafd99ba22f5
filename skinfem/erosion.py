"""The needle's path consumed as it fails (the paper's deleted cohesive elements): the axisymmetric core, or the
plane-strain strip.

A planar crack through the axis is not axisymmetric; a hole is. The core r < Rc of the cohesive cylinder is made
of cells that are deleted (eroded) when their mean strain energy density reaches

    W_c = 2 Gc / Rc     (MPa = mJ/mm^3)

the toughness of the crack a consumed slab creates, calibrated per created crack area: eroding the core over a
height dz opens the wall of the hole, 2 pi Rc dz, at the cost Gc per unit area, and the slab holds pi Rc^2 dz of
volume. In plane strain the same holds for the strip |x| < Rc on the symmetry line (``cohesive.mechanism =
'consumed-core'``): per unit thickness of the half model a slab Rc dz opens one wall dz, W_c = Gc / Rc. There the
symmetry line's mode I crack is the alternative; the strip fails by energy where the line under a round edge is
compressed and a mode I law never opens. Gc is the mode II (shear) toughness: the wall is sheared as the needle
pushes the core down (Shergold & Fleck's ring crack). W_c does not depend on the element size, so neither does
the dissipation per unit depth once the core is consumed across its radius (the prototype that calibrated per
cell area, Gc/h, was mesh-dependent).

An eroded cell keeps no strain energy and no contact; the needle touches the living cells: the top surface where its
cell lives and every face of a living cell next to the hole (one with an eroded facet-neighbour): the facets between
it and the eroded cell (the hole's floor and wall) and those it shares with the living cells beyond, which a wall
pushed out and dragged down by a flank wider than the core turns towards the needle (docs/findings/deep.md). Its
nodes that no living cell holds are kept in place by a linear spring of 1e-6 of the stiffest layer's shear modulus
about the last accepted state (no singular tangent, nothing measurable on the living cells).
Only the front erodes: a core cell with a facet on the top surface or on the hole, so the hole grows from the
surface under the needle (the energy density under a rounded tip peaks below the surface: without the rule the core
erodes from inside first, a void under a skin the tip then pushes in, which Newton cannot follow). A fragment,
living core cells that no chain of living cells joins to the skin outside the core once a front goes, erodes with
it (local criterion): it has no support, and the needle would drive it down through the eroded cells. Cells found past
W_c in an accepted state are eroded at the start of the next step, so a reported state is always an equilibrium of
the cells it shows; their strain energy at that moment is counted as eroded (dissipated). The elastic energy the
rest releases as they go is not: a quasi-static step loses it (it shows in the energy residual, as the kinetic
energy of a real snap would be damped).

That is the ``local`` criterion: a cell goes when it holds its own share of the crack's cost. The ``nonlocal``
criterion asks the same of the loading W / W_c averaged over a material length l (:mod:`skinfem.nonlocal_average`):
a front cell goes when the cell mean of that average reaches 1, so that the decisions do not follow the cells'
size at the edge's stress concentration once the cells resolve l. The ``griffith``
criterion asks the body instead (Griffith's energy balance, the one Shergold & Fleck's penetration model rests on):
the whole front is eroded on trial at the needle's position and the body re-balanced; the trial is kept if the
potential energy it released (strain and contact energy, before minus after) pays for the wall it creates,

    Pi_before - Pi_after >= Gc dA = sum over the front of W_c V     (mJ),

and undone otherwise. Removing a cell at fixed boundary displacements releases at least its own energy, so a front
whose every cell the local criterion would erode goes by Griffith's too. The trial is the whole front, across the
core: a tip much narrower than the core may not pay for it (the 5 um tip did not, README). Under a steadily cutting
needle the balance reads F dz = Gc 2 pi Rc dz: the core is cut once the needle pushes with about 2 pi Rc Gc (5.3 mN
with the paper's Gc and Rc) whatever the layer's stiffness, where the local criterion asks a soft layer for strains
it cannot reach (W_c = 119 x the paper's dermis mu). The released energy is what the erosion dissipates
(``eroded_energy``): Gc dA into the new wall, the excess into the snap a quasi-static step damps.
"""

from __future__ import annotations

from collections.abc import Sequence

import dolfinx
import dolfinx.fem.petsc
import numpy as np
import ufl
from mpi4py import MPI

from .assembly import assemble_scalar, assemble_vector, compile_form
from .nonlocal_average import GradientAverage

#: A Griffith trial whose quadratic estimate of the release (the front's energy plus half the Newton decrement,
#: when that is >= 0) is below this fraction of its cost is undone without solving. Measured on 89 unscreened trials
#: (paper's scene, h = 10 um, to 200 um): the estimate was 0.83-7.8 x the release; the rule would skip 22 of them,
#: none that paid for itself.
SCREEN = 0.5
#: The eroded cells' spring, a fraction of the stiffest layer's shear modulus (regularisation only).
SPRING = 1e-6
#: The first id of the exterior-facet integrals over the faces next to the hole (one per local facet index), above
#: every facet tag of :data:`skinfem.mesh.FACETS`.
HOLE_FACETS = 100


class CoreErosion:
    """``density``: (cell tag, UFL strain energy density (MPa) of the displacement u, its W_c (MPa)) per core layer;
    ``top_facets``: the top surface's; ``weight``: the volume factor (2 pi r); ``mu``: the stiffest shear modulus.
    Only the front erodes: a core cell with a facet on the top surface or on the hole (the hole grows from its
    surface, as the core is consumed under the needle, never as a void inside)."""

    def __init__(self, msh: dolfinx.mesh.Mesh, cell_tags, top_facets: np.ndarray,
                 density: list[tuple[int, object, float]], u, weight, mu: float, degree: int,
                 criterion: str = "local", surround: Sequence[tuple[int, object, float]] = (), length: float = 0.0):
        if criterion not in ("local", "nonlocal", "griffith"):
            raise ValueError(f"criterion = {criterion!r}: 'local', 'nonlocal' or 'griffith'")
        self.msh = msh
        self.criterion = criterion
        tdim = msh.topology.dim
        DG0 = dolfinx.fem.functionspace(msh, ("DG", 0))
        self.alive = dolfinx.fem.Function(DG0, name="alive")
        self.alive.x.array[:] = 1.0
        self._dof = DG0.dofmap.list.ravel()  # the DG0 dof of each cell (local, then ghost)
        self.u_ref = dolfinx.fem.Function(u.function_space)  # last accepted state (the eroded cells' spring)
        self.mu_spring = SPRING * mu
        n_local = msh.topology.index_map(tdim).size_local
        q = ufl.TestFunction(DG0)
        dx = ufl.Measure("dx", domain=msh, subdomain_data=cell_tags, metadata={"quadrature_degree": degree})
        core_all = np.concatenate([cell_tags.find(tag) for tag, _, _ in density]).astype(np.int32)  # ghosts too
        self.core = core_all[core_all < n_local]
        self.critical = np.full(n_local, np.inf)
        for tag, _, Wc in density:
            cells = cell_tags.find(tag)
            self.critical[cells[cells < n_local]] = Wc
        self._energy = compile_form(sum(W * q * weight * dx(tag) for tag, W, _ in density))
        self._volume = compile_form(q * weight * dx)
        self._vec = dolfinx.fem.petsc.create_vector(self._energy)
        self.volume = self._assemble(self._volume)
        # the nonlocal criterion's average of W / W_c over the living skin, the core and the cells round it
        # (``surround``: the same triples for the cells outside the core)
        self.average = None
        if criterion == "nonlocal":
            # W_c as Constants: scenes that differ in the toughness share the compiled kernels
            terms = [(tag, W, dolfinx.fem.Constant(msh, float(Wc))) for tag, W, Wc in [*density, *surround]]
            self.average = GradientAverage(
                msh, lambda v: sum(self.living(W / Wc) * v * weight * dx(tag) for tag, W, Wc in terms),
                self.alive, weight, length)
            self._mean = compile_form(self.average.field * q * weight * dx)
        self.pending: np.ndarray = np.zeros(0, dtype=np.int32)  # this rank's cells to erode at the next apply()
        self._pending_cell_energy = np.zeros(0)
        self._pending_energy = 0.0  # their strain energy (mJ)
        self._trial = np.zeros(0, dtype=np.int32)  # this rank's cells eroded on trial (griffith)
        self.trial_cost = 0.0  # Gc dA of the trial (mJ, all ranks)
        self.eroded_energy = 0.0  # mJ, of the modelled body
        # cell geometry for the depths: reference vertex coordinates of each local cell (2D: r | x, z; 3D: x, y, z)
        x = msh.geometry.x[msh.geometry.dofmap[:n_local]]
        gdim = msh.geometry.dim
        r = np.hypot(x[:, :, 0], x[:, :, 1]) if gdim == 3 else x[:, :, 0]
        z = x[:, :, gdim - 1]
        self._r_min, self._r_max = r.min(axis=1), r.max(axis=1)
        self._z_top, self._bottom = 0.0 - z.max(axis=1), 0.0 - z.min(axis=1)  # depths (mm)
        self._axis = np.flatnonzero(self._r_min < 1e-9 * max(1.0, float(np.abs(x).max())))
        self._axis = np.intersect1d(self._axis, self.core)
        # the front: a core cell can erode once one of its facets bounds the hole (or is the top surface)
        msh.topology.create_connectivity(tdim, tdim - 1)
        c2f = msh.topology.connectivity(tdim, tdim - 1)
        self._c2f = c2f.array.reshape(c2f.num_nodes, -1)  # the facets of each cell (local, then ghost)
        nf = msh.topology.index_map(tdim - 1).size_local + msh.topology.index_map(tdim - 1).num_ghosts
        self._top = np.zeros(nf, dtype=bool)
        self._top[top_facets] = True
        # the facets a hole can expose: those of the core's cells (the needle's contact is integrated there only)
        facets = np.unique(self._c2f[core_all].ravel()).astype(np.int32)
        self.core_facets = dolfinx.mesh.meshtags(msh, tdim - 1, facets, np.full(facets.size, 1, dtype=np.int32))
        # where the needle touches: the faces of the living cells next to the hole (a facet-neighbour eroded), the
        # hole's walls and floor and the faces between such a cell and the next: a wall pushed out and dragged down
        # by the needle's flank turns those to the needle (measured). Integrated over the facets of the core's cells
        # and of their neighbours, weighted by ``near`` (DG0: 1 on those cells).
        # each cell's facet-neighbours (local and ghost cells; -1 across the boundary)
        msh.topology.create_connectivity(tdim - 1, tdim)
        f2c = msh.topology.connectivity(tdim - 1, tdim)
        offsets, linked = f2c.offsets, f2c.array
        cells_all = self._c2f.shape[0]
        first = linked[offsets[:-1]]
        second = np.where(np.diff(offsets) > 1, linked[np.minimum(offsets[:-1] + 1, linked.size - 1)], -1)
        fc = self._c2f
        self._neighbours = np.where(first[fc] == np.arange(cells_all)[:, None], second[fc], first[fc])
        self._exists = self._neighbours >= 0
        rim = np.union1d(core_all, self._neighbours[core_all][self._exists[core_all]])
        touch = np.unique(self._c2f[rim].ravel()).astype(np.int32)
        # each of those facets is integrated once, on the rank that owns it, from one side (its first cell): the
        # needle's contact depends on the facet's trace only, the same from either side, and a one-sided integral
        # couples one cell's nodes (an interior-facet one couples two cells' in the Jacobian, which filled the
        # factorisation and cost four times the insertions, measured). The facet's weight is carried by its side's
        # cell, one component per local facet (``touch_weight``), and set from ``near`` on both sides.
        touch = touch[(touch < msh.topology.index_map(tdim - 1).size_local) & (np.diff(offsets)[touch] == 2)]
        side, other = linked[offsets[touch]], linked[offsets[touch] + 1]
        local = np.argmax(self._c2f[side] == touch[:, None], axis=1)
        self._touch = (side, other, local)
        n_faces = self._c2f.shape[1]
        #: (id, flattened (cell, local facet) pairs): the one-sided integration entities of the facets where the
        #: needle can touch the hole, one id per local facet index (ids HOLE_FACETS + k).
        self.touch_entities = [(HOLE_FACETS + k, np.column_stack([side[local == k], np.full((local == k).sum(), k)])
                                .ravel().astype(np.int32)) for k in range(n_faces)]
        self.touch_weight = dolfinx.fem.Function(dolfinx.fem.functionspace(msh, ("DG", 0, (n_faces,))),
                                                 name="touch_weight")
        self._touch_dof = self.touch_weight.function_space.dofmap.list.ravel()
        self.near = dolfinx.fem.Function(DG0, name="near_hole")
        self._in_core = np.zeros(cells_all, dtype=bool)
        self._in_core[core_all] = True
        self._flag = dolfinx.fem.Function(DG0)  # a per-cell flag carried between ranks

    def _assemble(self, form) -> np.ndarray:
        assemble_vector(self._vec, form)
        return self._vec.array_r[self._dof[: self.critical.size]]

    # -- forms ----------------------------------------------------------------------------------------------------
    def living(self, integrand):
        """``integrand`` on living cells, 0 on eroded ones (an eroded cell may be inverted: no NaN from it)."""
        return ufl.conditional(ufl.gt(self.alive, 0.5), integrand, 0.0)

    def spring_energy(self, w, weight, dx):
        """The eroded cells' regularising spring (mJ): 1/2 mu_s |grad(w - u_ref)|^2 on eroded cells."""
        g = ufl.grad(w - self.u_ref)
        return 0.5 * self.mu_spring * (1.0 - self.alive) * ufl.inner(g, g) * weight * dx

    def exposed(self, f):
        """``f`` on the interior facets between a living and an eroded cell (restricted from either side; a number,
        e.g. plane strain's unit weight, as it is)."""
        return abs(self.alive("+") - self.alive("-")) * ufl.as_ufl(f)("+")

    def touching(self, f, ds):
        """``f`` on the faces of the living cells next to the hole (see ``near``): ``ds`` is an exterior-facet
        measure whose subdomain data holds :attr:`touch_entities`."""
        terms = [self.touch_weight[k] * f * ds(tag) for k, (tag, _) in enumerate(self.touch_entities)]
        return sum(terms[1:], terms[0])

    def living_cells(self) -> np.ndarray:
        """This rank's cells (local and ghost) that are not eroded."""
        return np.flatnonzero(self.cell_alive()).astype(np.int32)

    def cells_next_to_hole(self) -> np.ndarray:
        """This rank's living cells (local and ghost) with an eroded facet-neighbour (``near``)."""
        return np.flatnonzero(self.near.x.array[self._dof] > 0.5).astype(np.int32)

    def cell_alive(self) -> np.ndarray:
        """Whether each of this rank's cells (local, then ghost) is living."""
        return self.alive.x.array[self._dof] > 0.5

    # -- history --------------------------------------------------------------------------------------------------
    def _front(self) -> np.ndarray:
        """Whether each core cell is living and on the front (a facet on the top surface or on an eroded cell)."""
        alive = self.cell_alive()
        bounding = self._top.copy()
        bounding[self._c2f[~alive]] = True
        return alive[self.core] & bounding[self._c2f[self.core]].any(axis=1)

    def state(self) -> dict:
        """Which cells are alive, the eroded cells' reference state, the cells due to go, the energy eroded."""
        pending, energy = self.alive.copy(), self.alive.copy()  # per cell: due to go, and its strain energy (mJ)
        pending.x.array[:] = 0.0
        energy.x.array[:] = 0.0
        pending.x.array[self._dof[self.pending]] = 1.0
        energy.x.array[self._dof[self.pending]] = self._pending_cell_energy
        return {"alive": self.alive.copy(), "u_ref": self.u_ref.copy(), "pending": pending, "pending_energy": energy,
                "eroded_energy": self.eroded_energy}

    def load_state(self, state: dict) -> None:
        self.alive.x.array[:] = state["alive"].x.array
        self._mark_near()
        self.u_ref.x.array[:] = state["u_ref"].x.array
        n_local = self.critical.size
        due = np.flatnonzero(state["pending"].x.array[self._dof[:n_local]] > 0.5).astype(np.int32)
        self.pending = due
        self._pending_cell_energy = state["pending_energy"].x.array[self._dof[due]]
        self._pending_energy = float(self._pending_cell_energy.sum())
        self.eroded_energy = float(state["eroded_energy"])

    def update(self, u: dolfinx.fem.Function) -> None:
        """An accepted state: re-anchor the springs; with the local or nonlocal criterion, mark its front cells whose
        loading has reached 1 for erosion at the next step."""
        self.u_ref.x.array[:] = u.x.array
        if self.criterion == "griffith":
            return
        density = self._assemble(self._energy) / np.maximum(self.volume, 1e-300)
        hit = self.core[self._front() & (self._loading(density)[self.core] >= 1.0)]
        if self.msh.comm.allreduce(int(hit.size), op=MPI.SUM):  # what goes may cut a fragment loose
            hit = np.union1d(hit, self._fragments(hit)).astype(np.int32)
        self.pending = hit
        self._pending_cell_energy = density[hit] * self.volume[hit]
        self._pending_energy = float(self._pending_cell_energy.sum())

    def _loading(self, density: np.ndarray) -> np.ndarray:
        """Each local cell's loading at the present displacement (-; a core cell on the front goes at 1): its mean
        strain energy density ``density`` (MPa) over its W_c, or with the nonlocal criterion the cell mean of the
        averaged W / W_c."""
        if self.average is None:
            return density / self.critical
        self.average.update()
        return self._assemble(self._mean) / np.maximum(self.volume, 1e-300)

    def front_ratio(self) -> float:
        """The largest loading of the front's cells (their strain energy density over W_c, or with the nonlocal
        criterion its average), at the present displacement (-; 0 with no front): below 1 the needle carries the
        core instead of consuming it."""
        density = self._assemble(self._energy) / np.maximum(self.volume, 1e-300)
        front = self.core[self._front()]
        loading = self._loading(density)
        mine = float(loading[front].max()) if front.size else 0.0
        return self.msh.comm.allreduce(mine, op=MPI.MAX)

    def _synced(self, flags: np.ndarray, add: bool = False) -> np.ndarray:
        """A per-cell flag (local, then ghost cells) made the owners' on the ghosts; with ``add``, an owner's flag
        is also raised where a rank ghosting the cell raised it."""
        f = self._flag.x
        f.array[:] = 0.0
        f.array[self._dof[flags]] = 1.0
        if add:
            f.scatter_reverse(dolfinx.la.InsertMode.add)
        f.scatter_forward()
        return f.array[self._dof] > 0.5

    def _fragments(self, going: np.ndarray) -> np.ndarray:
        """This rank's living core cells that no chain of living cells joins to the skin outside the core once the
        cells ``going`` (local) erode: fragments cut loose. They erode with them (their strain energy counted as
        eroded): a fragment has no support, and a needle pushing it drives it through the eroded cells."""
        n_local = self.critical.size
        alive = self.cell_alive().copy()
        gone = np.zeros(alive.size, dtype=bool)
        gone[going] = True
        alive &= ~self._synced(gone)
        held = alive & ~self._in_core
        comm = self.msh.comm
        while True:
            while True:  # along living cells on this rank
                grown = held | (alive & (held[self._neighbours] & self._exists).any(axis=1))
                if (grown == held).all():
                    break
                held = grown
            synced = self._synced(held, add=True)
            if not comm.allreduce(int((synced != held).sum()), op=MPI.SUM):
                break
            held = synced
        return np.flatnonzero(alive[:n_local] & ~held[:n_local] & self._in_core[:n_local]).astype(np.int32)

    def trial(self, u: dolfinx.fem.Function) -> int:
        """Griffith: erode the whole front of the balanced state u on trial; the number of cells (all ranks).
        :meth:`keep` or :meth:`undo` ends the trial."""
        self.u_ref.x.array[:] = u.x.array
        self._trial = self.core[self._front()]
        comm = self.msh.comm
        self.trial_cost = comm.allreduce(float((self.critical[self._trial] * self.volume[self._trial]).sum()),
                                         op=MPI.SUM)
        n = comm.allreduce(int(self._trial.size), op=MPI.SUM)
        self._set_alive(self._trial, 0.0)
        return n

    def keep(self, released: float) -> None:
        """The trial paid for itself: its cells stay eroded, ``released`` (mJ) counted as dissipated."""
        self.eroded_energy += released
        self._trial = np.zeros(0, dtype=np.int32)

    def undo(self) -> None:
        """The trial did not pay for itself: its cells live again."""
        self._set_alive(self._trial, 1.0)
        self._trial = np.zeros(0, dtype=np.int32)

    def _set_alive(self, cells: np.ndarray, value: float) -> None:
        self.alive.x.array[self._dof[cells]] = value
        self.alive.x.scatter_forward()
        self._mark_near()

    def _mark_near(self) -> None:
        """``near`` = 1 on the living local cells with an eroded facet-neighbour (ghosts from their owners)."""
        alive = self.cell_alive()
        n_local = self.critical.size
        nb, exists = self._neighbours[:n_local], self._exists[:n_local]
        near = alive[:n_local] & (~alive[nb] & exists).any(axis=1)
        self.near.x.array[self._dof[:n_local]] = near.astype(float)
        self.near.x.scatter_forward()
        side, other, local = self._touch
        near_all = self.near.x.array[self._dof]
        weight = self.touch_weight.x.array.reshape(-1, len(self.touch_entities))
        weight[:] = 0.0  # this rank's own (not scattered: each rank weights the facets it integrates)
        weight[self._touch_dof[side], local] = np.maximum(near_all[side], near_all[other])

    def apply(self) -> int:
        """Erode the marked cells (the start of a step); the number eroded over all ranks."""
        n = self.msh.comm.allreduce(int(self.pending.size), op=MPI.SUM)
        if n:
            self._set_alive(self.pending, 0.0)
            self.eroded_energy += self.msh.comm.allreduce(self._pending_energy, op=MPI.SUM)
        self.pending = np.zeros(0, dtype=np.int32)
        self._pending_energy = 0.0
        return n

    # -- reported -------------------------------------------------------------------------------------------------
    def depths(self) -> tuple[float, float, float]:
        """(hole from the surface down along the axis, deepest eroded cell, farthest eroded cell from the axis)
        in mm of the reference configuration."""
        comm = self.msh.comm
        dead = ~self.cell_alive()[: self.critical.size]
        axis_alive = self._axis[~dead[self._axis]]
        first_alive = float(self._z_top[axis_alive].min()) if axis_alive.size else np.inf
        through = comm.allreduce(first_alive, op=MPI.MIN)
        eroded = np.flatnonzero(dead)
        deepest = comm.allreduce(float(self._bottom[eroded].max()) if eroded.size else 0.0, op=MPI.MAX)
        if not np.isfinite(through):  # the whole core column eroded
            through = deepest
        radius = comm.allreduce(float(self._r_max[eroded].max()) if eroded.size else 0.0, op=MPI.MAX)
        return through, deepest, radius


class ErosionOnset:
    """The onset of erosion as an event the steps land on (:class:`skinfem.stepping.Event`), for the local and
    nonlocal criteria: its measure is the square root of the front's largest loading (an energy density over W_c,
    about quadratic in the load, so its root is about linear over a step), armed for a step that starts with no cell
    due to go and, unless ``every``, before the first erosion (the breakthrough). The row that ends a located step
    holds the force at which the front's first cell reaches its criterion (the loading within 2 % of 1), not the
    force of a step's travel later."""

    def __init__(self, erosion: CoreErosion, every: bool):
        self.erosion, self.every = erosion, every

    def armed(self) -> bool:
        e = self.erosion
        if not self.every and e.eroded_energy > 0.0:
            return False
        return not e.msh.comm.allreduce(int(e.pending.size), op=MPI.SUM)  # a snap's cascade is no onset

    def measure(self) -> float:
        return float(np.sqrt(self.erosion.front_ratio()))


class FrontSettling:
    """The consumed core's front at a balanced state within a step (the hybrid stepper's settling): the local
    criterion erodes its cells past W_c; Griffith's erodes the whole front on trial and keeps it once the body is
    balanced again if the potential energy released pays for the wall it creates. ``potential``: the body's total
    potential energy (mJ) as a UFL form of a displacement."""

    def __init__(self, erosion: CoreErosion, potential):
        self.erosion, self._potential_of = erosion, potential
        self._potential = None  # the potential's compiled form (griffith), built at the first trial
        self._before = 0.0  # the potential before the trial (mJ)

    def settle(self, u: dolfinx.fem.Function, solver) -> bool:
        """Erode now the cells the balanced state u lets go: those past W_c (local), or the front on trial
        (griffith; with the balancing ``solver``, a trial whose quadratic estimate of the release falls short of
        SCREEN x its cost is undone at once); whether any went."""
        erosion = self.erosion
        if erosion.criterion != "griffith":
            erosion.update(u)
            return erosion.apply() > 0
        if self._potential is None:
            self._potential = compile_form(self._potential_of(u))
        self._before = assemble_scalar(self._potential)
        if erosion.trial(u) == 0:
            return False
        # the quadratic model's release: the trial cells' energy plus what one Newton step would release
        # (a negative decrement, an indefinite tangent near an instability, is no estimate: the trial is solved)
        decrement = solver.newton_decrement()
        estimate = self._before - assemble_scalar(self._potential) + decrement
        if decrement >= 0.0 and estimate < SCREEN * erosion.trial_cost:
            erosion.undo()
            return False
        return True

    def keep(self, u: dolfinx.fem.Function) -> bool:
        """After a trial, with u balanced again: whether the release pays for the crack area (Griffith); a trial
        that does not is undone (the caller restores u). The local criterion keeps what went."""
        erosion = self.erosion
        if erosion.criterion != "griffith":
            return True
        assert self._potential is not None, "kept only after a trial"
        released = self._before - assemble_scalar(self._potential)
        if released >= erosion.trial_cost:
            erosion.keep(released)
            return True
        erosion.undo()
        return False
