"""Coulomb friction of the skin on the rigid needle, with an elastic stick, on the surfaces the needle touches.

Over a step the skin point at x (current position, mm) moves relative to the needle by d = (x - x_n) -
(z_tip - z_tip,n) e_z, x_n and z_tip,n the last accepted state. Its tangential slip splits into an elastic part e
(the stick, mm) and a sliding part, as in plasticity (Wriggers, Computational Contact Mechanics, ch. 5; Laursen,
2002). The step's trial elastic slip and the friction traction on the skin (MPa, per reference area) are

    e_tr = P (e_n + d),   t = -mu p e_tr / max(eps, |e_tr|),

P the projection on the needle's tangent plane (normal n = grad g of the signed distance g), p the contact
pressure (:mod:`skinfem.contact`), e_n the elastic slip of the last accepted state. A point with |e_tr| <= eps
sticks (stiffness mu p / eps); one past it slides and carries mu p (Coulomb's |t| <= mu p, the slip opposite to t).
The accepted state keeps the returned elastic slip e = e_tr eps / max(eps, |e_tr|), so a point that sticks carries
its traction from step to step: the stick does not creep, whatever the step. This is the backward-Euler return
map; its tangent (UFL's derivative of the residual) is the consistent one, and not symmetric. e lives at the
displacement's nodes, set there from the accepted state and interpolated on the surfaces. A node forgets its stick
(e = 0) once it is farther than ``reach`` from the needle: not where its own pressure is 0, since the node at the
edge of a contact zone holds the elastic slip of the surface between it and the next node, which is in contact. It
is not the gradient of an energy: it enters the residual as a virtual work.

Reported: the axial force of friction on the needle (N, + resisting insertion) and the work dissipated, summed
over the accepted steps as the traction's work on the step's sliding, mu p <|e_tr| - eps>_+ (mJ; exact for the
return map). The stick's elastic energy, at most mu p eps / 2 per unit area, is not counted.
"""

from __future__ import annotations

import dolfinx
import ufl

from .assembly import assemble_scalar, compile_form
from .contact import PenaltyContact


class CoulombFriction:
    """``coefficient`` mu (-), ``slip_mm`` eps (mm), the elastic slip at which a sticking point starts to slide;
    ``position(w)`` the current position of the displacement expression w
    (:meth:`skinfem.kinematics.Kinematics.position`), ``surface(density)`` the integral over the contact surfaces
    of a density per reference area (:meth:`skinfem.problem.Problem.on_surface`); ``touchable()`` whether the
    contact can act on each local dof node (or None: on all; :meth:`skinfem.probes.NodeProbe.touchable`); ``reach_mm``:
    the gap beyond which a node forgets its stick (mm)."""

    def __init__(self, contact: PenaltyContact, coefficient: float, slip_mm: float, V, position, surface,
                 axis: int, reach_mm: float, touchable=lambda: None):
        self.contact, self.position, self.surface, self.axis = contact, position, surface, axis
        self.touchable = touchable
        msh = V.mesh
        # mu and eps as Constants: scenes that differ only in them share compiled kernels
        self.mu, self.eps = dolfinx.fem.Constant(msh, float(coefficient)), dolfinx.fem.Constant(msh, float(slip_mm))
        self.reach = dolfinx.fem.Constant(msh, float(reach_mm))
        self.u_n = dolfinx.fem.Function(V, name="friction_u_n")  # displacement of the last accepted state
        self.e_n = dolfinx.fem.Function(V, name="friction_elastic_slip")  # its elastic slip (mm), nodal
        self._e = dolfinx.fem.Function(V)  # the returned elastic slip of the accepted state, before it is in force
        self.tip_n = dolfinx.fem.Constant(msh, float(contact.tip_height.value))  # its tip height (mm)
        self._next: tuple | None = None  # the accepted state, committed when the next step starts
        self.dissipated = 0.0  # mJ, of the modelled part of the skin
        self._forms: dict = {}

    def trial(self, w):
        """(trial elastic slip e_tr (mm, a vector in the tangent plane), its length (mm), contact pressure p (MPa))
        at the points of w."""
        x = ufl.variable(self.position(w))
        n = ufl.diff(self.contact.gap(x), x)
        e = ufl.unit_vector(self.axis, len(x))
        q = self.e_n + x - self.position(self.u_n) - (self.contact.tip_height - self.tip_n) * e
        e_tr = q - ufl.dot(q, n) * n
        length = ufl.sqrt(ufl.dot(e_tr, e_tr) + (1e-6 * self.eps) ** 2)  # smooth at 0, where max() picks eps
        return e_tr, length, self.contact.pressure(x)

    def _scaled_slip(self, w):
        """mu p e_tr / max(eps, |e_tr|) (MPa): minus the friction traction on the skin."""
        e_tr, length, p = self.trial(w)
        return self.mu * p / ufl.max_value(self.eps, length) * e_tr

    def virtual_work(self, w, v):
        """The friction's part of the residual: minus the virtual work of the traction on the skin (N mm per unit v)."""
        return self.surface(ufl.dot(self._scaled_slip(w), v))

    def needle_force_density(self, w):
        """Axial force of friction on the needle per reference area (MPa, + = resisting insertion)."""
        return self._scaled_slip(w)[self.axis]

    def _density(self, key: str, w):
        if key == "force":
            return self.needle_force_density(w)
        _, length, p = self.trial(w)
        return self.mu * p * ufl.max_value(length - self.eps, 0.0)  # MPa mm: the step's sliding work per area

    def _form(self, key: str, w):
        if (key, id(w)) not in self._forms:
            self._forms[key, id(w)] = (compile_form(self.surface(self._density(key, w))), w)  # w kept: its id
        return self._forms[key, id(w)][0]

    def _returned(self, w) -> dolfinx.fem.Expression:
        """The returned elastic slip (mm) of the state w, at the displacement's nodes (0 beyond the reach)."""
        if ("returned", id(w)) not in self._forms:
            e_tr, length, _ = self.trial(w)
            near = ufl.le(self.contact.gap(self.position(w)), self.reach)
            e = ufl.conditional(near, self.eps / ufl.max_value(self.eps, length), 0.0) * e_tr
            V = self.e_n.function_space
            self._forms["returned", id(w)] = (dolfinx.fem.Expression(e, V.element.interpolation_points()), w)
        return self._forms["returned", id(w)][0]

    def force(self, w) -> float:
        """Axial friction force on the needle (N) of the modelled part at the state w."""
        return assemble_scalar(self._form("force", w))

    def update(self, w: dolfinx.fem.Function) -> None:
        """Accept the converged state w: add the step's frictional work and return its elastic slip; w becomes the
        reference of the next step when that starts (:meth:`start_step`), so the accepted state's friction stays
        readable until then."""
        self.start_step()
        self.dissipated += assemble_scalar(self._form("dissipation", w))
        self._e.interpolate(self._returned(w))
        touchable = self.touchable()
        if touchable is not None:
            bs = self._e.function_space.dofmap.index_map_bs
            self._e.x.array.reshape(-1, bs)[~touchable] = 0.0
        self._e.x.scatter_forward()
        self._next = (w.x.array.copy(), float(self.contact.tip_height.value), self._e.x.array.copy())

    def start_step(self) -> None:
        """Make the last accepted state the reference of the step (called before the needle moves)."""
        if self._next is not None:
            self.u_n.x.array[:], self.tip_n.value, self.e_n.x.array[:] = self._next
            self._next = None

    def state(self) -> dict:
        """The reference of the next step (the last accepted state and its elastic slip) and the work dissipated
        so far."""
        u_n, e_n = self.u_n.copy(), self.e_n.copy()
        tip_n = float(self.tip_n.value)
        if self._next is not None:
            u_n.x.array[:], tip_n, e_n.x.array[:] = self._next
        return {"u_n": u_n, "tip_n": tip_n, "e_n": e_n, "dissipated": self.dissipated}

    def load_state(self, state: dict) -> None:
        self.u_n.x.array[:] = state["u_n"].x.array
        self.e_n.x.array[:] = state["e_n"].x.array
        self.tip_n.value = state["tip_n"]
        self.dissipated = float(state["dissipated"])
        self._next = None
