"""What is checked before any mesh is built, beyond the scene's schema: the estimated cost against the budget
(:mod:`skinfem.cost`) and the PETSc options (:func:`skinfem.solver.check_petsc_options`)."""

from __future__ import annotations

from . import cost, regime
from .scene import BULK_TO_SHEAR, SceneError
from .solver import check_petsc_options


def warnings(scene) -> list[str]:
    """What a scene may get wrong without being invalid: a skin domain small for the needle; a sliding side over
    layers left at the default compressibility; an onset located under generalized-alpha with rho_infinity > 0."""
    from .needle import make_needle

    out = []
    travel = scene.motion.max_travel - scene.needle.initial_gap_mm
    contact = make_needle(scene.needle).contact_radius_at(max(travel, 0.0))
    reach = DOMAIN_FACTOR * (max(travel, 0.0) + contact)
    if scene.skin.radius_mm < reach:
        out.append(f"skin.radius_mm = {scene.skin.radius_mm} is less than {DOMAIN_FACTOR:g} x (final travel + contact "
                   f"radius) = {reach:.3g} mm: its {scene.skin.sides} side may change the answer. Measured: a "
                   "cone with a 150 um base punctured at 110, 147 and 164 um of travel with skin radii of 0.3, 0.6 "
                   "and 1.0 mm, its force at 300 um falling 34.8 -> 23.6 -> 20.4 mN; the paper's needle deep in the "
                   "forearm skin at 600 um 223 -> 147 -> 106 -> 71 mN with radii of 0.6, 1.2, 2.4 and 4.8 mm; "
                   "compare two radii, or model what holds the skin there (docs/howto.md)")
    default_kappa = [layer.name for layer in scene.skin.layers if layer.bulk_modulus_MPa is None]
    if scene.skin.sides == "sliding" and default_kappa:
        nu = (3.0 * BULK_TO_SHEAR - 2.0) / (6.0 * BULK_TO_SHEAR + 2.0)  # Poisson's ratio of kappa/mu
        out.append(f"skin.sides = 'sliding' with the default bulk modulus ({BULK_TO_SHEAR:g} x the shear modulus, "
                   f"nu = {nu:.3f}) in {', '.join(default_kappa)}: held only by its sides' symmetry, the column of "
                   "skin can sink by compressing them. Measured: the paper's needle deep in the forearm skin punctured "
                   "at 296 um of travel with the hypodermis at 20 x, at 84 um at 500 x (nu = 0.499); tissue is nearly "
                   "incompressible over an insertion: set skin.layers.N.bulk_modulus_MPa")
    rho = scene.solver.rho_infinity
    if scene.solver.locate_erosion != "off" and regime.estimate(scene).analysis == "dynamic" and rho > 0.0:
        af = rho / (rho + 1.0)
        out.append(f"solver.locate_erosion = {scene.solver.locate_erosion!r} with solver.rho_infinity = {rho:g}: a "
                   f"dynamic step's row holds its forces at the alpha-level, {af:.3g} of the step before the state "
                   "whose criterion the step lands on, so the breakthrough is located to that share of its step; "
                   "rho_infinity = 0 puts both at the step's end (as the deep demos)")
    return out


#: A skin radius below this multiple of (final travel + contact radius there) draws a warning: a rule of thumb from
#: the measured sensitivity quoted in the warning (the skin deforms over a few times the indentation).
DOMAIN_FACTOR = 3.0


def preflight(scene, force: bool = False) -> cost.Cost:
    """The scene's estimated cost; raises :class:`SceneError` (one line per problem) for PETSc options PETSc
    refuses or no solver reads, and for a cost over the budget unless ``force``."""
    symmetric = scene.contact.friction_coefficient == 0.0
    problems = check_petsc_options(dict(scene.solver.petsc_options), symmetric,
                                   reused=scene.solver.factorisation != "every-iteration")
    if problems:
        raise SceneError("invalid scene:\n" + "\n".join(f"  {p}" for p in problems))
    return cost.check(scene, force)
