"""The indentation problem of a scene on a tagged model: function space, energy, boundary conditions, and the
functionals a run reports (needle force, reactions, contact area, stresses).

The energy is a function of a displacement *expression* w, so the same terms serve the quasi-static residual
(w = u) and the generalized-alpha one (w = (1 - alpha_f) u + alpha_f u_n).
"""

from __future__ import annotations


import dolfinx
import dolfinx.fem.petsc
import numpy as np
import ufl

from . import ogden, physics
from .cohesive import SymmetryCrack
from .contact import ContactMultiplier, PenaltyContact
from .erosion import CoreErosion
from .friction import CoulombFriction
from .kinematics import Kinematics
from .material_points import MaterialPoints
from .materials import cauchy_stress, isochoric_pk2, law_of, small_strain_stress
from .mesh import FACETS, Model, layer_tag
from .needle import SymbolicNeedle, make_needle
from .probes import NodeProbe
from .viscoelastic import Viscoelasticity


class Problem:
    def __init__(self, scene, model: Model):
        self.scene, self.model = scene, model
        msh = model.mesh
        self.gdim = msh.geometry.dim
        deg = scene.mesh.degree
        self.V = dolfinx.fem.functionspace(msh, ("Lagrange", deg, (self.gdim,)))
        self.u = dolfinx.fem.Function(self.V, name="displacement")
        self.kin = Kinematics(model.kind, ufl.SpatialCoordinate(msh))
        self.w = self.kin.weight()
        self.axis = self.gdim - 1
        self.tip = dolfinx.fem.Constant(msh, float(scene.needle.initial_gap_mm))
        self.shape = make_needle(scene.needle)
        self.q_dev = scene.mesh.quadrature_degree or max(2 * deg - 2, 1)
        reduced = scene.mesh.volumetric_integration == "reduced"
        self.q_vol = min(max(2 * deg - 2, 1), self.q_dev) if reduced else self.q_dev
        self.q_mass = 2 * deg  # the consistent mass, exact on straight-sided cells
        self.dx = ufl.Measure("dx", domain=msh, subdomain_data=model.cell_tags)
        self.ds = ufl.Measure("ds", domain=msh, subdomain_data=model.facet_tags)
        self.layers = scene.skin.layers
        self.laws = [law_of(layer) for layer in self.layers]
        self.layer_of_cell = self._layer_of_cell()
        self.points = (MaterialPoints(msh, self.layer_of_cell, self.layers, self.q_dev)
                       if scene.mesh.ogden_evaluation == "pointwise" else None)
        # kappa (MPa), DG0: data, not a literal, so that scenes that differ only in it share compiled kernels
        self.bulk_modulus = self._cellwise([layer.bulk_modulus for layer in self.layers])
        self.shear_modulus = self._cellwise([law.shear_modulus for law in self.laws])  # mu (MPa), DG0
        self.density = self._cellwise([layer.density_t_per_mm3 for layer in self.layers])  # rho (t/mm^3), DG0
        self.cracks = self._cracks()
        self.erosion = self._erosion()
        self.nodes = NodeProbe(self.V, model, self.shape, self.tip, self.erosion, scene.mesh.h_path,
                               scene.needle.tip_radius_mm)
        augmented = scene.contact.enforcement == "augmented-lagrangian"
        k = physics.penalty(scene)  # N/mm^3
        self.multiplier = (ContactMultiplier(self.V, k, physics.penetration_tolerance(scene), self.nodes.all_gaps,
                                             self.nodes.penetration) if augmented else None)
        self.contact = PenaltyContact(SymbolicNeedle(self.shape, msh), model.kind, dolfinx.fem.Constant(msh, k),
                                      self.tip, self.multiplier.field if self.multiplier is not None else None)
        self.visco = Viscoelasticity(self.layers, msh, self.q_dev)
        self._t_state = self._t_eval = 0.0  # time (s) of the last accepted state, and of the next evaluation
        # Contact acts on the top surface and on the crack faces as they open; on the crack faces with the
        # cohesive law's nodal rule (dolfinx 0.9 drops one of two integrals over the same facets that use
        # different rules, one of them custom: measured, so each facet set keeps one rule).
        q_facet = {"quadrature_degree": 2 * deg + 2}
        self.dS_exposed = self.ds_touch = None
        if self.erosion is None:
            self.ds_contact = sum((c.ds for c in self.cracks), self.ds(FACETS["top"], metadata=q_facet))
        else:
            # the interior facets a consumed core's hole can expose (those of the core's cells); the faces where the
            # needle's contact acts, one-sided (skinfem.erosion), beside the top surface in one measure (dolfinx 0.9
            # takes one set of integration entities per integral type and form)
            self.dS_exposed = ufl.Measure("dS", domain=msh, metadata=q_facet,
                                          subdomain_data=self.erosion.core_facets)(1)
            fdim = msh.topology.dim - 1
            top = dolfinx.cpp.fem.compute_integration_domains(
                dolfinx.fem.IntegralType.exterior_facet, msh.topology._cpp_object,
                model.facet_tags.find(FACETS["top"]), fdim)
            self.ds_touch = ufl.Measure("ds", domain=msh, metadata=q_facet,
                                        subdomain_data=[(FACETS["top"], top), *self.erosion.touch_entities])
            self.ds_contact = self.ds_touch(FACETS["top"])
        self.bcs = self._boundary_conditions()
        mu_f = scene.contact.friction_coefficient
        self.friction = (CoulombFriction(self.contact, mu_f, physics.friction_slip(scene), self.V, self.kin.position,
                                         self.on_surface, self.axis, physics.friction_reach(scene),
                                         self.nodes.touchable) if mu_f > 0.0 else None)

    def _cracks(self) -> list[SymmetryCrack]:
        if not self.scene.cohesive.enabled or self.scene.consumes_core:
            return []
        planes = {"plane-strain": ["crack_x"], "half": ["crack_y"],
                  "quarter": ["crack_x", "crack_y"][: self.scene.cohesive.planes]}[self.scene.skin.model]
        law = physics.cohesive_law(self.scene)
        cracks = []
        for name in planes:
            cracks.append(SymmetryCrack(law, self.V, self.model.facet_tags, FACETS[name],
                                        axis=0 if name == "crack_x" else 1, weight=self.w, name=name,
                                        viscosity=self.scene.cohesive.viscosity_s,
                                        layer_laws=physics.layer_laws(self.scene),
                                        notch=self.scene.cohesive.notch_depth_mm))
        return cracks

    def _erosion(self) -> CoreErosion | None:
        """The consumed core (see :mod:`skinfem.erosion`); None with crack planes or no fracture."""
        if not (self.scene.cohesive.enabled and self.scene.consumes_core):
            return None
        F = self.kin.F(self.u)
        density, surround = [], []  # (cell tag, W (MPa), W_c (MPa)) in the core, and round it
        for i, layer in enumerate(self.layers):
            W = self.laws[i].energy(F) + ogden.volumetric_energy(F, self.bulk_modulus)
            Wc = physics.erosion_energy_density(self.scene, layer.name)
            density.append((layer_tag(i, True), W, Wc))
            surround.append((layer_tag(i), W, Wc))
        top = self.model.facet_tags.find(FACETS["top"])
        cohesive = self.scene.cohesive
        return CoreErosion(self.model.mesh, self.model.cell_tags, top, density, self.u, self.w,
                           max(layer.shear_modulus for layer in self.layers), self.q_dev,
                           criterion=cohesive.core_criterion, surround=surround, length=cohesive.core_length)

    def _layer_of_cell(self) -> np.ndarray:
        """The layer index of every local cell (ghosts included)."""
        imap = self.model.mesh.topology.index_map(self.model.mesh.topology.dim)
        layer_of_cell = np.zeros(imap.size_local + imap.num_ghosts, dtype=np.int64)
        tags = self.model.cell_tags
        for i in range(len(self.layers)):
            for tag in (layer_tag(i), layer_tag(i, True)):
                layer_of_cell[tags.indices[tags.values == tag]] = i
        return layer_of_cell

    def _cellwise(self, values: list[float]) -> dolfinx.fem.Function:
        """A cellwise-constant (DG0) field with the value values[i] in layer i."""
        f = dolfinx.fem.Function(dolfinx.fem.functionspace(self.model.mesh, ("DG", 0)))
        f.x.array[:] = np.asarray(values)[self.layer_of_cell]
        f.x.scatter_forward()  # the owners' values on the ghost cells
        return f

    def isochoric_energy(self, i: int, F):
        """Isochoric energy density (MPa) of layer i at the deformation gradient F: an Ogden layer's at the material
        points (:mod:`skinfem.material_points`) or symbolic, as the scene's ``mesh.ogden_evaluation`` says; every
        other law's symbolic (:mod:`skinfem.materials`)."""
        if self.points is not None and self.layers[i].law == "ogden":
            return self.points.density(F)
        return self.laws[i].energy(F)

    @property
    def fracture(self) -> bool:
        """Whether the skin can break: crack planes or a consumed core."""
        return bool(self.cracks) or self.erosion is not None

    def on_surface(self, density):
        """Integral over the surfaces the needle can touch of ``density`` (a UFL expression per reference area):
        the top surface and the crack faces, or with erosion the living cells' top and the interior faces of the living
        cells next to the hole (its walls and floor, and the faces such a cell shares with the next: a wall dragged
        down and pushed out by the flank turns those to the needle)."""
        if self.erosion is None:
            return density * self.w * self.ds_contact
        e = self.erosion
        return e.alive * density * self.w * self.ds_contact + e.touching(density * self.w, self.ds_touch)

    # -- energy ---------------------------------------------------------------------------------------------------
    def layer_dx(self, i: int, degree: int):
        return self.dx((layer_tag(i), layer_tag(i, True)), metadata={"quadrature_degree": degree})

    def elastic_energy(self, w, viscous: bool = False):
        """Strain energy (mJ = N mm) of the displacement expression w with the instantaneous moduli. With
        ``viscous``, the step's incremental viscoelastic potential instead (see :mod:`skinfem.viscoelastic`).

        Where the volumetric and isochoric rules are the same (the default), each layer's energy is one integral,
        so that the Jacobian is one pass over the cells. Otherwise the volumetric energy is one integral over the
        whole mesh with the layers' bulk moduli as a cellwise field: dolfinx 0.9 assembles wrong kernels where one
        subdomain's integrals mix a quadrature-element coefficient (the material points, the Prony variables) with
        a second quadrature rule (measured)."""
        F = self.kin.F(w)
        merged = self.q_vol == self.q_dev
        total = 0
        if not merged:
            U = ogden.volumetric_energy(F, self.bulk_modulus)
            if self.erosion is not None:
                U = self.erosion.living(U)
            total = U * self.w * self.dx(metadata={"quadrature_degree": self.q_vol})
        for i in range(len(self.layers)):
            W = self.isochoric_energy(i, F)
            prony = self.visco.layers.get(i) if viscous else None
            if prony is not None:
                W = prony.step_energy(W, F)
            if merged:
                W = W + ogden.volumetric_energy(F, self.bulk_modulus)
            if self.erosion is not None:
                W = self.erosion.living(W)
            total += W * self.w * self.layer_dx(i, self.q_dev)
        return total

    def contact_energy(self, w):
        return self.on_surface(self.contact.energy_density(self.kin.position(w)))

    def energy(self, w):
        """The step's potential (mJ) whose derivative is the residual of the reversible terms: strain energy
        (incremental viscoelastic where a layer has a Prony series) and contact penalty (and with erosion the
        eroded cells' regularising spring)."""
        total = self.elastic_energy(w, viscous=True) + self.contact_energy(w)
        if self.erosion is not None:
            total += self.erosion.spring_energy(w, self.w, self._spring_dx())
        return total

    def _spring_dx(self):
        """Where the eroded cells' spring acts: the core's cells (the only ones that erode), with a rule exact for
        its grad-grad integrand; the layers' own rule where that is exact, so that a core cell's Jacobian is one
        kernel and one insertion (an integral over every cell cost as much as the strain energy's, measured)."""
        exact = 2 * self.scene.mesh.degree - 2
        if self.q_dev < exact:  # a scene's lower rule: its own kernel (one subdomain mixing rules is not safe)
            return self.dx(metadata={"quadrature_degree": exact})
        core = tuple(layer_tag(i, True) for i in range(len(self.layers)))
        return self.dx(core, metadata={"quadrature_degree": self.q_dev})

    def cohesive_work(self, w, v):
        """Virtual work of the crack tractions (None without cracks): the non-conservative part of the residual."""
        terms = [c.virtual_work(w, v) for c in self.cracks]
        return sum(terms[1:], terms[0]) if terms else None

    def work(self, w, v):
        """Virtual work of the non-conservative terms (crack tractions, friction; None if neither): the residual's
        part that is not the derivative of :meth:`energy`."""
        cohesive = self.cohesive_work(w, v)
        if self.friction is None:
            return cohesive
        friction = self.friction.virtual_work(w, v)
        return friction if cohesive is None else cohesive + friction

    @property
    def symmetric(self) -> bool:
        """Whether the Jacobian is symmetric (friction makes it not)."""
        return self.friction is None

    def update_history(self, w: dolfinx.fem.Function) -> None:
        """Accept a converged step: irreversible crack-opening history, viscoelastic internal variables and the
        friction's reference state from the displacement w."""
        if self.friction is not None:
            self.friction.update(w)
        for c in self.cracks:
            c.update(w)
        if self.erosion is not None:
            self.erosion.update(w)
        if self.visco:
            self.visco.update(self.kin.F(w))
        if self.multiplier is not None:
            self.multiplier.update(w)
        self._t_state = self._t_eval

    def state(self) -> dict:
        """The problem's history between steps (this rank's part): the needle position, the time of the last
        accepted state, the cracks', the consumed core's, the Prony layers' and the friction's internal state."""
        return {"tip": float(self.tip.value), "t_state": self._t_state, "t_eval": self._t_eval,
                "cracks": [c.state() for c in self.cracks], "visco": self.visco.state(),
                "erosion": self.erosion.state() if self.erosion is not None else None,
                "friction": self.friction.state() if self.friction is not None else None,
                "multiplier": self.multiplier.state() if self.multiplier is not None else None}

    def load_state(self, state: dict) -> None:
        self.tip.value = state["tip"]
        self._t_state, self._t_eval = float(state["t_state"]), float(state["t_eval"])
        for c, s in zip(self.cracks, state["cracks"]):
            c.load_state(s)
        self.visco.load_state(state["visco"])
        if self.erosion is not None:
            self.erosion.load_state(state["erosion"])
        if self.friction is not None:
            self.friction.load_state(state["friction"])
        if self.multiplier is not None:
            self.multiplier.load_state(state["multiplier"])

    def mass(self, a, v):
        """Consistent mass form: integral of rho a.v (t/mm^3 x mm/s^2 x mm = N mm... per unit v), one integral over
        the mesh with a cellwise density (no layer integral mixes its rule with the material points')."""
        return self.density * ufl.inner(a, v) * self.w * self.dx(metadata={"quadrature_degree": self.q_mass})

    def damping(self, v, dv):
        """Rayleigh damping form C(v, dv) = a_M M(v, dv) + b_K K0(v, dv) (N mm/s per unit dv), with K0 the
        small-strain stiffness of each layer (shear modulus mu, bulk modulus kappa, cellwise); None if both are
        zero."""
        aM, bK = self.scene.solver.rayleigh_mass_per_s, self.scene.solver.rayleigh_stiffness_s
        if aM == 0.0 and bK == 0.0:
            return None
        form = aM * self.mass(v, dv) if aM > 0.0 else 0
        if bK > 0.0:
            sigma = small_strain_stress(self.kin.small_strain(v), self.shear_modulus, self.bulk_modulus)
            form += bK * ufl.inner(sigma, self.kin.small_strain(dv)) * self.w * self.dx(
                metadata={"quadrature_degree": self.q_vol})
        return form

    def momentum_form(self, v):
        """Axial momentum of the modelled skin (N s) for the velocity field v."""
        return self.density * v[self.axis] * self.w * self.dx(metadata={"quadrature_degree": self.q_mass})

    def set_time(self, t: float, move_needle: bool = True) -> None:
        """The residual is next evaluated at time t (s): move the needle to its prescribed position (unless it
        moves under its own dynamics, :mod:`skinfem.impact`) and give the time-dependent laws (viscoelastic layers,
        regularised cracks) their step from the last accepted state."""
        if self.friction is not None:
            self.friction.start_step()
        if self.multiplier is not None:
            self.multiplier.start_step()
        if move_needle:
            self.place_needle(self.scene.motion.travel(t))
        self._t_eval = t
        if self.erosion is not None:
            self.erosion.apply()
        self.visco.set_step(t - self._t_state)
        for c in self.cracks:
            c.set_step(t - self._t_state)

    def place_needle(self, travel: float) -> None:
        """Put the needle tip ``travel`` mm below its initial position."""
        self.tip.value = self.scene.needle.initial_gap_mm - travel

    @property
    def travel(self) -> float:
        """Current needle travel (mm)."""
        return self.scene.needle.initial_gap_mm - float(self.tip.value)

    # -- boundary conditions --------------------------------------------------------------------------------------
    def _boundary_conditions(self):
        ft, V, fdim = self.model.facet_tags, self.V, self.model.mesh.topology.dim - 1
        zero = np.zeros(self.gdim, dtype=dolfinx.default_scalar_type)
        sliding = self.scene.skin.sides == "sliding"
        held = ("bottom",) if sliding else ("bottom", "lateral")
        fixed = np.concatenate([ft.find(FACETS[n]) for n in held]).astype(np.int32)
        bcs = [dolfinx.fem.dirichletbc(zero, dolfinx.fem.locate_dofs_topological(V, fdim, fixed), V)]
        cracked = {c.name for c in self.cracks}
        # one displacement component held: on the symmetry planes, and on a sliding side (its normal: r or x)
        for comp, names in ((0, ("sym_x", "crack_x")), (1, ("sym_y", "crack_y"))):
            present = [n for n in names if n in self.model.symmetry and n not in cracked]
            present += ["lateral"] if sliding and comp == 0 else []
            if not present:
                continue
            facets = np.concatenate([ft.find(FACETS[n]) for n in present]).astype(np.int32)
            Vc = V.sub(comp)
            dofs = dolfinx.fem.locate_dofs_topological(Vc, fdim, facets)
            bcs.append(dolfinx.fem.dirichletbc(dolfinx.default_scalar_type(0.0), dofs, Vc))
        self.fixed_facets = fixed
        return bcs

    # -- reported quantities --------------------------------------------------------------------------------------
    def force_form(self, w):
        """Axial force on the needle (N, + = resisting insertion): contact pressure and friction, as a scalar form of
        the displacement expression w."""
        density = self.contact.needle_force_density(self.kin.position(w), self.axis)
        if self.friction is not None:
            density = density + self.friction.needle_force_density(w)
        return self.on_surface(density)

    def backing_force_form(self, w):
        """Axial force on the patch's backing (N, + = resisting insertion), part of :meth:`force_form`'s contact
        force (0 without a backing)."""
        return self.on_surface(self.contact.backing_force_density(self.kin.position(w), self.axis))

    def contact_area_form(self, w):
        p = self.contact.pressure(self.kin.position(w))
        return self.on_surface(ufl.conditional(ufl.gt(p, 0.0), 1.0, 0.0))

    def stress_expression(self, w):
        """(von Mises stress (MPa), det F) per layer, as UFL expressions: list of (vm_i, J). With a Prony series,
        the stress of the last accepted state (w must be the state the internal variables were updated with)."""
        F = self.kin.F(w)
        vms = []
        for i in range(len(self.layers)):
            sigma = cauchy_stress(F, self.laws[i], self.bulk_modulus)
            if (prony := self.visco.layers.get(i)) is not None:
                dS = prony.viscous_pk2() - (1.0 - prony.g_inf) * isochoric_pk2(F, self.laws[i])
                sigma = sigma + F * dS * F.T / ufl.det(F)
            vms.append(ogden.von_mises(sigma))
        return vms, ufl.det(F)

    @property
    def stress_points_degree(self) -> int:
        """Quadrature degree of the points where stresses are sampled (the internal variables' with a Prony series)."""
        return self.q_dev if self.visco else 2
