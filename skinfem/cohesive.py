"""Cohesive zone: bilinear (linear softening) traction-separation law with Benzeggagh-Kenane (BK) mixed mode.

Opening jump (mm): normal dn (> 0 opening) and tangential dt (a vector, or its norm). With one initial stiffness K
(N/mm^3) in every mode:

    onset   d0n = Tn/K, d0t = Tt/K;  final  dfn = 2 Gn/Tn, dft = 2 Gt/Tt
    mode mix  B = dt^2 / (<dn>^2 + dt^2)
    BK (Camanho-Davila 2002):  d0 = sqrt(d0n^2 + (d0t^2 - d0n^2) B^eta),  df = (d0n dfn + (d0t dft - d0n dfn) B^eta)/d0
    effective opening lam = sqrt(<dn>^2 + dt^2), history kappa = max over the past of lam
    damage  D = df (m - d0) / (m (df - d0)) clipped to [0, 1], m = max(kappa, lam)
    traction  tn = (1 - D) K <dn> + K min(dn, 0)  (no damage and no interpenetration in compression),  tt = (1 - D) K dt

so the work of separation in a fixed mode mix is Gc(B) = Gn + (Gt - Gn) B^eta, and unloading follows the secant to
the origin (no healing). Tc and Gc are the physics; K is the numerical stiffness of this intrinsic law. Units: MPa,
N/mm (1 N/mm = 1000 J/m^2), mm.

On a symmetry plane of the model (plane strain, 3D half and quarter) the crack is pure mode I by symmetry:
:class:`SymmetryCrack` applies the law on the one face the model holds, with opening 2 u.m.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import dolfinx
import numpy as np
import ufl
from mpi4py import MPI

from .needle import NUMPY, UFL


def _damage(m, d0, df, ops):
    """D = df (m - d0) / (m (df - d0)) clipped to [0, 1], for the largest opening m (> 0)."""
    return ops.max(0.0, ops.min(1.0, df * (m - d0) / (m * (df - d0))))


@dataclass(frozen=True)
class BilinearBK:
    Tn: float  # mode I strength (MPa)
    Gn: float  # mode I toughness (N/mm)
    Tt: float  # mode II/III strength (MPa)
    Gt: float  # mode II/III toughness (N/mm)
    K: float  # initial stiffness (N/mm^3)
    eta: float = 1.0  # BK exponent

    def __post_init__(self):
        for name in ("Tn", "Gn", "Tt", "Gt", "K", "eta"):
            if not getattr(self, name) > 0:
                raise ValueError(f"cohesive law: {name} = {getattr(self, name)} must be > 0")
        for mode, T, G in (("mode I", self.Tn, self.Gn), ("mode II", self.Tt, self.Gt)):
            if 2 * G / T <= T / self.K:
                raise ValueError(f"cohesive law, {mode}: final opening 2G/T = {2 * G / T:.4g} mm must exceed the "
                                 f"onset T/K = {T / self.K:.4g} mm (raise K)")

    @classmethod
    def from_section(cls, section, K: float) -> "BilinearBK":
        """The law of a scene's :class:`skinfem.scene.Cohesive` section (toughness in J/m^2) with stiffness K."""
        return cls(Tn=section.normal_strength_MPa, Gn=1e-3 * section.normal_toughness_J_per_m2,
                   Tt=section.shear_strength_MPa, Gt=1e-3 * section.shear_toughness_J_per_m2, K=K,
                   eta=section.bk_exponent)

    @classmethod
    def paper(cls, K: float) -> "BilinearBK":
        """The reference paper's Table 2 (Lin & Lan 2019), the scene's defaults: Tn = 0.7333 MPa,
        Gn = 37.405 J/m^2, Tt = 0.440 MPa, Gt = 33.664 J/m^2, eta = 1."""
        from .scene import Cohesive

        return cls.from_section(Cohesive(), K)

    def toughness(self, B):
        """Gc(B) = Gn + (Gt - Gn) B^eta (N/mm)."""
        return self.Gn + (self.Gt - self.Gn) * B**self.eta

    def onset_final(self, B):
        d0n, d0t = self.Tn / self.K, self.Tt / self.K
        dfn, dft = 2 * self.Gn / self.Tn, 2 * self.Gt / self.Tt
        Be = B**self.eta
        d0 = (d0n**2 + (d0t**2 - d0n**2) * Be) ** 0.5
        return d0, (d0n * dfn + (d0t * dft - d0n * dfn) * Be) / d0

    @property
    def mode_one_openings(self) -> tuple[float, float]:
        """(onset Tn/K, final 2 Gn/Tn) openings of pure mode I (mm)."""
        return self.Tn / self.K, 2.0 * self.Gn / self.Tn

    @property
    def mode_one_law(self) -> "ModeOne":
        return ModeOne(self.K, self.Tn, self.Gn)

    def effective_opening(self, dn, dt2, ops=NUMPY, eps2: float = 0.0):
        """lam = sqrt(<dn>^2 + |dt|^2 + eps2) (mm): the history variable's argument (``eps2`` keeps its
        derivative finite at zero opening inside forms)."""
        pos = ops.max(dn, 0.0)
        return ops.sqrt(pos * pos + dt2 + eps2)

    def traction(self, dn, dt, kappa, ops=UFL):
        """(tn, tt) in MPa for normal opening dn, tangential opening dt (scalar, or a UFL vector) and history kappa."""
        dt2 = ufl.inner(dt, dt) if ops is UFL else dt * dt
        pos = ops.max(dn, 0.0)
        lam = self.effective_opening(dn, dt2, ops, eps2=1e-30)
        d0, df = self.onset_final(dt2 / (lam * lam))  # mode mix B
        D = _damage(ops.max(kappa, lam), d0, df, ops)
        return (1.0 - D) * self.K * pos + self.K * (dn - pos), (1.0 - D) * self.K * dt

    def mode_one(self, dn, kappa, ops=UFL, viscous=None):
        """Normal traction (MPa) of a pure mode I opening dn (mm) with history kappa (see :class:`ModeOne`)."""
        return self.mode_one_law.traction(dn, kappa, ops, viscous)

    def mode_one_damage(self, kappa: np.ndarray) -> np.ndarray:
        return self.mode_one_law.damage(kappa)

    def mode_one_energies(self, kappa, dn, ops=UFL):
        return self.mode_one_law.energies(kappa, dn, ops)


@dataclass(frozen=True)
class ModeOne:
    """Pure mode I of the bilinear law: stiffness K (N/mm^3), strength Tn (MPa), toughness Gn (N/mm). Each is a
    number, or a field (a UFL function in forms, an array of nodal values in numpy) for a law that varies along
    the crack (one per skin layer)."""

    K: Any
    Tn: Any
    Gn: Any

    @property
    def openings(self):
        """(onset Tn/K, final 2 Gn/Tn) openings (mm)."""
        return self.Tn / self.K, 2.0 * self.Gn / self.Tn

    def traction(self, dn, kappa, ops=UFL, viscous=None):
        """Normal traction (MPa) of the opening dn (mm) with history kappa (no tangential opening).
        ``viscous = (D_n, a)``: viscous regularisation, the damage is a D_n + (1 - a) D(max(kappa, dn)) with D_n the
        regularised damage of the last accepted state and a = eta / (eta + dt)."""
        pos = ops.max(dn, 0.0)
        D = _damage(ops.max(ops.max(kappa, pos), 1e-300), *self.openings, ops)
        if viscous is not None:
            D_n, a = viscous
            D = a * D_n + (1.0 - a) * D
        return (1.0 - D) * self.K * pos + self.K * (dn - pos)

    def damage(self, kappa: np.ndarray) -> np.ndarray:
        d0, df = self.openings
        return _damage(np.maximum(kappa, 1e-300), d0, df, NUMPY)

    def energies(self, kappa, dn, ops=UFL):
        """(dissipated, stored) energy per unit crack area (N/mm) at history kappa and current opening dn:
        dissipated = work of the monotonic curve up to kappa minus what the secant unloading gives back; stored =
        t dn / 2 (the secant branch, and the compression penalty)."""
        (d0, df), Tc = self.openings, self.Tn
        k = ops.min(ops.max(kappa, d0), df)
        t_k = Tc * (df - k) / (df - d0)  # traction on the softening branch at k
        work = 0.5 * Tc * d0 + 0.5 * (Tc + t_k) * (k - d0)
        return work - 0.5 * t_k * k, 0.5 * self.traction(dn, kappa, ops) * dn


def nodal_rule(facet: str, degree: int) -> dict:
    """Quadrature metadata with points at the Lagrange nodes of a facet (weights: the row sums / HRZ lumping of
    the facet mass matrix). Nodal integration of a stiff cohesive law avoids the traction oscillations of Gauss
    rules (Schellekens & de Borst 1993) and puts the history variable exactly at the nodes."""
    if facet == "interval":
        pts = {1: [[0.0], [1.0]], 2: [[0.0], [1.0], [0.5]]}[degree]
        wts = {1: [0.5, 0.5], 2: [1 / 6, 1 / 6, 2 / 3]}[degree]
    elif facet == "triangle":
        v = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]
        if degree == 1:
            pts, wts = v, [1 / 6] * 3
        else:  # HRZ: diagonal of the P2 mass matrix (6 and 32 parts of 180) scaled to the area 1/2
            pts = v + [[0.5, 0.5], [0.0, 0.5], [0.5, 0.0]]
            wts = [0.5 * 6 / 114] * 3 + [0.5 * 32 / 114] * 3
    else:
        raise ValueError(f"nodal rule: facet {facet!r} not supported")
    return {"quadrature_rule": "custom", "quadrature_points": np.asarray(pts, dtype=float),
            "quadrature_weights": np.asarray(wts, dtype=float), "quadrature_degree": degree}


class SymmetryCrack:
    """A mode I crack on the symmetry plane X[axis] = 0, facets tagged ``tag``. The model holds one face; its
    mirror image moves opposite, so the opening is dn = 2 u[axis] and the face carries the full traction t(dn):
    the work per unit face area is Gc/2 (the whole crack, both faces, dissipates Gc per unit crack area).

    History: kappa, the largest past opening, at the facet nodes (a scalar Lagrange function of the
    displacement's degree), where the nodal rule evaluates the traction.

    ``viscosity`` eta (s) > 0: viscous regularisation of the softening (Abaqus' damage stabilisation): the damage
    that acts relaxes towards the inviscid one, dD_v/dt = (D - D_v)/eta, integrated backward-Euler on each step
    (D_v = (eta D_v,n + dt D)/(eta + dt)); its dissipation is summed at the nodes as 1/2 K dn^2 dD_v (trapezoidal in
    dn^2). It needs the step length: ``set_step(dt)`` before each solve, as the viscoelastic layers."""

    def __init__(self, law: BilinearBK, V, facet_tags, tag: int, axis: int, weight=1.0, name: str = "crack",
                 viscosity: float = 0.0, layer_laws: list[tuple[float, BilinearBK]] | None = None,
                 notch: float = 0.0):
        """``layer_laws``: [(depth of the layer's bottom (mm), its law), ...] from the top down, for a law that
        changes with the layer; a node on an interface takes the upper layer's law. ``notch`` (mm): the nodes
        less deep than this start fully failed (a traction-free cut from the surface)."""
        msh = V.mesh
        self.law, self.axis, self.weight, self.tag, self.name = law, axis, weight, tag, name
        self.viscosity = viscosity
        deg = V.ufl_element().basix_element.degree
        self.Q = dolfinx.fem.functionspace(msh, ("Lagrange", deg))
        self.kappa = dolfinx.fem.Function(self.Q, name="crack_opening_history_mm")
        fdim = msh.topology.dim - 1
        self.nodes = dolfinx.fem.locate_dofs_topological(self.Q, fdim, facet_tags.find(tag))
        self.X = self.Q.tabulate_dof_coordinates()[self.nodes, : msh.geometry.dim]  # reference node positions
        self.z = self.X[:, -1]
        self.r = np.linalg.norm(self.X[:, :-1], axis=1)  # distance from the needle axis
        nown = self.Q.dofmap.index_map.size_local
        self.owned = self.nodes < nown
        self._mode_one(layer_laws)
        notched = -self.z < notch - 1e-12
        cut = self.nodes[notched]
        final = self.mode_nodes.openings[1]  # a number, or one per node where the law changes with the layer
        self.kappa.x.array[cut] = final[notched] if np.ndim(final) else final
        self.kappa0 = self.kappa.copy() if notch > 0.0 else None  # the notch is cut, not dissipated: not counted
        if viscosity > 0.0:
            self.Dv = dolfinx.fem.Function(self.Q, name="crack_damage_regularised")
            self.Dv.x.array[cut] = 1.0
            self.diss = dolfinx.fem.Function(self.Q, name="crack_dissipation_N_per_mm")  # per unit crack area
            self.a = dolfinx.fem.Constant(msh, 1.0)  # eta / (eta + dt)
            self._dn_prev = np.zeros(self.nodes.size)
        facet_cell = {1: "interval", 2: "triangle"}[fdim]
        self.ds = ufl.Measure("ds", domain=msh, subdomain_data=facet_tags, subdomain_id=tag,
                              metadata=nodal_rule(facet_cell, deg))
        self.gdim = msh.geometry.dim

    def opening(self, w):
        return 2.0 * w[self.axis]

    def _mode_one(self, layer_laws) -> None:
        """The mode I law in forms (``self.mode``) and at the nodes (``self.mode_nodes``)."""
        uniform = not layer_laws or all((L.K, L.Tn, L.Gn) == (self.law.K, self.law.Tn, self.law.Gn)
                                        for _, L in layer_laws)
        if uniform:  # in forms its numbers as Constants: cracks that differ only in them share compiled kernels
            law = self.mode_nodes = self.law.mode_one_law
            self.mode = ModeOne(*(dolfinx.fem.Constant(self.Q.mesh, float(v)) for v in (law.K, law.Tn, law.Gn)))
            return
        bottoms = np.array([d for d, _ in layer_laws])
        idx = np.minimum(np.searchsorted(bottoms + 1e-9, -self.z), len(layer_laws) - 1)
        K = np.array([layer_laws[i][1].K for i in idx])
        Tn = np.array([layer_laws[i][1].Tn for i in idx])
        Gn = np.array([layer_laws[i][1].Gn for i in idx])
        fields = []
        for values, default in ((K, self.law.K), (Tn, self.law.Tn), (Gn, self.law.Gn)):
            f = dolfinx.fem.Function(self.Q)
            f.x.array[:] = default
            f.x.array[self.nodes] = values
            fields.append(f)
        self.mode = ModeOne(*fields)
        self.mode_nodes = ModeOne(K, Tn, Gn)

    def _viscous(self):
        return (self.Dv, self.a) if self.viscosity > 0.0 else None

    def set_step(self, dt: float) -> None:
        """The residual is next evaluated dt (s) after the last accepted state: the regularisation's step."""
        if self.viscosity > 0.0:
            self.a.value = self.viscosity / (self.viscosity + max(dt, 0.0))

    def virtual_work(self, w, v):
        """Cohesive term of the residual for displacement expression w and test function v (N mm per unit v)."""
        t = self.mode.traction(self.opening(w), self.kappa, viscous=self._viscous())
        return t * v[self.axis] * self.weight * self.ds

    def energy_forms(self, w):
        """(dissipated, stored) cohesive energy of the modelled part (mJ) as forms: half of the crack's."""
        dn = self.opening(w)
        if self.viscosity > 0.0:
            stored = 0.5 * self.mode.traction(dn, self.kappa, viscous=(self.Dv, 1.0)) * dn
            return 0.5 * self.diss * self.weight * self.ds, 0.5 * stored * self.weight * self.ds
        diss, stored = self.mode.energies(self.kappa, dn)
        if self.kappa0 is not None:
            diss = diss - self.mode.energies(self.kappa0, dn)[0]
        return 0.5 * diss * self.weight * self.ds, 0.5 * stored * self.weight * self.ds

    def failed_area_form(self):
        """Area (mm^2; plane strain: x thickness) of the fully failed part of the modelled face."""
        if self.viscosity > 0.0:
            return ufl.conditional(ufl.ge(self.Dv, 1.0), 1.0, 0.0) * self.weight * self.ds
        df = self.mode.openings[1]
        return ufl.conditional(ufl.ge(self.kappa, df), 1.0, 0.0) * self.weight * self.ds

    def nodal_opening(self, u: dolfinx.fem.Function) -> np.ndarray:
        return 2.0 * u.x.array.reshape(-1, self.gdim)[self.nodes, self.axis]

    def update(self, u: dolfinx.fem.Function) -> None:
        """Irreversibility: kappa = max(kappa, <dn>) at the crack nodes, for the converged displacement u (and
        with viscosity the regularised damage and its dissipation)."""
        k = self.kappa.x.array
        dn = np.maximum(self.nodal_opening(u), 0.0)
        k[self.nodes] = np.maximum(k[self.nodes], dn)
        if self.viscosity > 0.0:
            a = float(self.a.value)
            Dv = self.Dv.x.array
            new = a * Dv[self.nodes] + (1.0 - a) * self.mode_nodes.damage(k[self.nodes])
            dn2 = dn**2 + self._dn_prev**2
            self.diss.x.array[self.nodes] += 0.25 * self.mode_nodes.K * dn2 * (new - Dv[self.nodes])
            Dv[self.nodes] = new
            self._dn_prev[:] = dn

    def state(self) -> dict:
        """The crack's history: the largest opening (and with viscosity the regularised damage, its dissipation
        and the last opening) at the nodes."""
        out = {"kappa": self.kappa.copy()}
        if self.viscosity > 0.0:
            dn = dolfinx.fem.Function(self.Q)
            dn.x.array[self.nodes] = self._dn_prev
            out.update(Dv=self.Dv.copy(), diss=self.diss.copy(), dn_prev=dn)
        return out

    def load_state(self, state: dict) -> None:
        self.kappa.x.array[:] = state["kappa"].x.array
        if self.viscosity > 0.0:
            self.Dv.x.array[:], self.diss.x.array[:] = state["Dv"].x.array, state["diss"].x.array
            self._dn_prev[:] = state["dn_prev"].x.array[self.nodes]

    def damage(self) -> np.ndarray:
        """Damage D in [0, 1] at the crack nodes (the regularised one with viscosity)."""
        if self.viscosity > 0.0:
            return self.Dv.x.array[self.nodes].copy()
        return self.mode_nodes.damage(self.kappa.x.array[self.nodes])

    def depths(self, comm: MPI.Comm, pressed: np.ndarray | None = None,
               path_radius: float = np.inf) -> tuple[float, float, float]:
        """Depths below the undeformed surface (mm): (cracked from the surface down to, the deepest fully failed
        node, the deepest damaged node). 'Cracked from the surface' is the shallowest node on the needle's path
        (within ``path_radius`` of the axis: a 3D crack plane reaches far beyond the needle, whose cut is what
        matters) that is neither past the onset of softening nor ``pressed`` (a mask of the nodes in contact with
        the needle, which holds those faces shut). With the paper's law the traction vanishes only at an opening
        2 Gc/Tc = 0.1 mm, larger than the epidermis is thick, so the crack tip is taken where softening starts (the
        cohesive zone's front)."""
        D = self.damage()
        cracked = (D > 0.0) if pressed is None else (D > 0.0) | pressed
        cracked |= self.r > path_radius
        D, z, ok = D[self.owned], self.z[self.owned], cracked[self.owned]
        intact = float(-z[~ok].max()) if np.any(~ok) else np.inf
        failed = float(-z[D >= 1.0].min()) if np.any(D >= 1.0) else 0.0
        damaged = float(-z[D > 0.0].min()) if np.any(D > 0.0) else 0.0
        return (comm.allreduce(intact, op=MPI.MIN), comm.allreduce(failed, op=MPI.MAX),
                comm.allreduce(damaged, op=MPI.MAX))

    def front_height(self, comm: MPI.Comm, u: dolfinx.fem.Function, path_radius: float = np.inf) -> float:
        """Current height (mm) of the crack's front on the needle's path: the shallowest node not past the onset of
        softening, moved by u (-inf: none intact)."""
        intact = (self.damage() <= 0.0) & (self.r <= path_radius) & self.owned
        if not np.any(intact):
            return comm.allreduce(-np.inf, op=MPI.MAX)
        z = self.z[intact] + u.x.array.reshape(-1, self.gdim)[self.nodes[intact], -1]
        k = int(np.argmax(self.z[intact]))
        return comm.allreduce(float(z[k]), op=MPI.MAX)

    def reach(self, comm: MPI.Comm) -> float:
        """Largest distance from the needle axis of a damaged node (mm): how far the crack has spread sideways
        (0 for the plane-strain crack line; in 3D at most the cohesive radius, which then confines it)."""
        D = self.damage()[self.owned]
        r = self.r[self.owned]
        return comm.allreduce(float(r[D > 0.0].max()) if np.any(D > 0.0) else 0.0, op=MPI.MAX)
