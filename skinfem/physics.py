"""The physics a scene implies: the numbers the terms are built with, derived from the scene's data (pure) and its
mesh size. The scene says what is modelled; this module says with what stiffnesses, tolerances and laws.

- the contact penalty (N/mm^3): ``contact.penalty_N_per_mm3``, or ``penalty_factor`` x E of the top layer / h at
  the path (the usual E/h scaling: the penalty's compliance stays a fixed fraction of an element's);
- the augmented Lagrangian's penetration tolerance (mm): 2 % of the tip radius unless given;
- the friction's elastic slip, where a stick starts to slide (mm): 1 % of h at the path unless given;
- the gap beyond which a skin node forgets its stick (mm): h at the path;
- the cohesive law of the crack faces, per layer (:class:`skinfem.cohesive.BilinearBK`: MPa, N/mm, N/mm^3), its
  stiffness ``stiffness_factor`` x E / h unless given;
- the consumed core's critical strain energy density per layer (MPa): 2 Gc / Rc (cylinder), Gc / Rc (strip).
"""

from __future__ import annotations

import dataclasses

from .cohesive import BilinearBK


def penalty(scene) -> float:
    """Contact penalty stiffness (N/mm^3; see :class:`skinfem.scene.Contact`)."""
    if scene.contact.penalty_N_per_mm3 is not None:
        return scene.contact.penalty_N_per_mm3
    return scene.contact.penalty_factor * scene.skin.layers[0].youngs_modulus / scene.mesh.h_path


def penetration_tolerance(scene) -> float:
    """The augmented Lagrangian's penetration tolerance within a step (mm; see :class:`skinfem.scene.Contact`)."""
    c = scene.contact
    return c.penetration_tolerance_mm if c.penetration_tolerance_mm is not None else 0.02 * scene.needle.tip_radius_mm


def friction_slip(scene) -> float:
    """The elastic slip at which a sticking point starts to slide (mm; see :class:`skinfem.scene.Contact`)."""
    c = scene.contact
    return c.friction_slip_mm if c.friction_slip_mm is not None else 0.01 * scene.mesh.h_path


def friction_reach(scene) -> float:
    """The gap beyond which a skin node forgets its stick (mm, :mod:`skinfem.friction`): a cell at the path, so that
    the nodes at the edges of a contact zone keep theirs (how little the forces depend on it: docs/findings/deep.md,
    2026-12-25, later)."""
    return scene.mesh.h_path


def cohesive_law(scene, layer: str | None = None) -> BilinearBK:
    """The crack faces' law, or that of the named layer's part of the crack: the section's law unless
    ``cohesive.layers`` gives the layer its own, whose stiffness then scales with that layer's modulus (see
    :class:`skinfem.scene.Cohesive`). Raises ValueError for a law that cannot be built (onset past failure)."""
    c = scene.cohesive
    own = c.layers.get(layer) if layer is not None else None
    basis = next(la for la in scene.skin.layers if la.name == layer) if own else scene.skin.layers[0]
    law = BilinearBK.from_section(c, c.stiffness_N_per_mm3 or c.stiffness_factor * basis.youngs_modulus
                                  / scene.mesh.h_path)
    if own is None:
        return law
    return dataclasses.replace(law, Tn=own.normal_strength_MPa or law.Tn,
                               Gn=1e-3 * own.normal_toughness_J_per_m2 if own.normal_toughness_J_per_m2 else law.Gn)


def layer_laws(scene) -> list[tuple[float, BilinearBK]]:
    """[(depth of the layer's bottom (mm), its cohesive law)] from the top down."""
    return [(b, cohesive_law(scene, layer.name)) for b, layer in zip(scene.skin.layer_bottoms_mm, scene.skin.layers)]


def erosion_energy_density(scene, layer: str) -> float:
    """The consumed core's critical strain energy density in the named layer (MPa): Gc times the wall a unit volume
    of the core opens, 2 Gc / Rc for a cylinder (axisymmetric, 3D), Gc / Rc for the plane-strain strip, with Gc its
    shear toughness (N/mm) and Rc the cohesive radius (mm): see :mod:`skinfem.erosion`."""
    own = scene.cohesive.layers.get(layer)
    G = (own.shear_toughness_J_per_m2 if own and own.shear_toughness_J_per_m2
         else scene.cohesive.shear_toughness_J_per_m2)
    walls = 1.0 if scene.skin.model == "plane-strain" else 2.0  # wall per volume: 1 / Rc (strip), 2 / Rc (cylinder)
    return walls * 1e-3 * G / scene.cohesive.radius_mm
