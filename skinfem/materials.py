"""The skin's hyperelastic laws behind one small interface.

A law is the isochoric strain energy W(F) of a layer (MPa = mJ/mm^3), written in UFL on the isochoric part of the
3x3 deformation gradient F; the volumetric energy U(J) = kappa/4 (J^2 - 1 - 2 ln J) is the same for every law
(:func:`skinfem.ogden.volumetric_energy`). Stresses are derived from the energy. A law also states its initial
shear modulus and its incompressible uniaxial nominal stress (numpy), which the skin library plots against its
sources and the tests check against the forms.

Laws: :class:`skinfem.ogden.Ogden` (N-term Ogden, Abaqus convention) and :class:`skinfem.demiray.Demiray`
(exponential in the first invariant: strain stiffening). A new law is a module with a class of this shape and one
line in :data:`LAWS`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import numpy as np
import ufl

from .demiray import Demiray
from .ogden import Ogden, volumetric_energy


class IsochoricLaw(Protocol):
    """What the forms and the reports need of a layer's law."""

    @property
    def shear_modulus(self) -> float:
        """Initial shear modulus (MPa)."""
        ...

    def energy(self, F) -> ufl.core.expr.Expr:
        """Isochoric energy density (MPa) at the 3x3 deformation gradient F (UFL)."""
        ...

    def uniaxial_nominal_stress(self, stretch: np.ndarray) -> np.ndarray:
        """Nominal (first Piola) stress (MPa) in incompressible uniaxial tension at the given stretches."""
        ...


#: The laws a layer can name (``skin.layers[].law``), built from the layer's parameters.
LAWS: dict[str, Callable[[Any], IsochoricLaw]] = {
    "ogden": lambda layer: Ogden(tuple(layer.mu_MPa), tuple(layer.alpha)),
    "demiray": lambda layer: Demiray(layer.mu_MPa[0], layer.stiffening),
}


def law_of(layer) -> IsochoricLaw:
    """The law of a :class:`skinfem.scene.Layer`."""
    return LAWS[layer.law](layer)


def isochoric_pk2(F, law: IsochoricLaw):
    """S = 2 dW_iso/dC = F^-1 dW_iso/dF (MPa) at F."""
    Fv = ufl.variable(F)
    return ufl.inv(Fv) * ufl.diff(law.energy(Fv), Fv)


def small_strain_stress(e, mu, kappa):
    """The isotropic small-strain stress 2 mu dev(e) + kappa tr(e) I (MPa) of a 3x3 strain e: the stress of every
    law at small strain, mu its initial shear modulus and kappa the bulk modulus (MPa)."""
    return 2.0 * mu * ufl.dev(e) + kappa * ufl.tr(e) * ufl.Identity(3)


def cauchy_stress(F, law: IsochoricLaw, kappa):
    """Cauchy stress (MPa) of the law with bulk modulus kappa: sigma = (1/J) dW/dF F^T."""
    Fv = ufl.variable(F)
    P = ufl.diff(law.energy(Fv) + volumetric_energy(Fv, kappa), Fv)
    return P * Fv.T / ufl.det(Fv)
