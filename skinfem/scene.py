"""Scene: the validated, frozen description of one simulation.

A scene is a TOML file. Every quantity carries its unit in its name (``_mm``, ``_MPa``, ``_s``, ...); internally
skinfem uses mm, N, MPa (= N/mm^2), s and t/mm^3 (tonnes per mm^3, so that N = t mm/s^2).

The defaults reproduce the reference paper's scene (Abaqus/Explicit study of a microneedle in forearm skin):
skin cylinder 600 um across and 800 um deep, Table 1 one-term Ogden layers, rounded-tip cone of tip radius 20 um,
base radius 100 um and length 600 um, velocity ramped 0 -> 0.36 mm/s in 0.1 s. What the paper leaves open is chosen
here and stated where it is defined (epidermis thickness, bulk modulus).

Everything is validated before any mesh is built; :func:`load_scene` raises :class:`SceneError` with one line per
offending field naming its value and the allowed range.
"""

from __future__ import annotations

import itertools
import math
import re
import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Discriminator, Field, Tag, ValidationError, field_validator, model_validator

from . import skins

#: Dorsal forearm epidermis incl. stratum corneum, about 75 um (Sandby-Moller et al. 2003); the paper omits it.
EPIDERMIS_THICKNESS_MM = skins.EPIDERMIS_THICKNESS_MM
#: Default bulk modulus as a multiple of the initial shear modulus (nu = 0.475), Abaqus/Explicit's own default
#: compressibility for a nominally incompressible (D = 0) hyperelastic material.
BULK_TO_SHEAR = 20.0
#: Soft tissue density, 1.1 g/cm^3 in t/mm^3.
SKIN_DENSITY = 1.1e-9


#: Physical bounds of the schema: a value outside them is a typo or a unit slip, not a skin.
MAX_MODULUS_MPA = 1e3  # |mu_i| of a skin layer (skin is 1e-4 ... 1e2 MPa)
MAX_BULK_TO_SHEAR = 1e5  # kappa/mu: nu = 0.499995; beyond, the volumetric penalty only ruins the conditioning
MAX_LAYER_MM = 100.0
MAX_STRENGTH_MPA = 1e3  # cohesive strengths (skin fails at 1 ... 30 MPa)
MAX_TOUGHNESS = 1e6  # J/m^2 (skin: 10 ... 3e4)
MAX_STIFFNESS = 1e12  # N/mm^3, penalty and cohesive stiffnesses
#: The stretches (principal, isochoric) over which an Ogden law must be Drucker-stable: 0.2 ... 5 in every mode.
STABLE_STRETCH = 5.0
#: Largest number of field outputs a run may ask for (each is a full copy of the fields on disk).
MAX_OUTPUTS = 10000


class _Strict(BaseModel):
    """Strict: no bool or string is read as a number, no float as an integer; every number finite."""

    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True, strict=True, allow_inf_nan=False,
                              use_attribute_docstrings=True)


def drucker_instability(mu: list[float], alpha: list[float], stretch: float = STABLE_STRETCH, n: int = 81):
    """The first isochoric principal stretches (l1, l2, l3) within [1/stretch, stretch] where the incompressible
    Ogden law W = sum 2 mu_i/alpha_i^2 (l1^a_i + l2^a_i + l3^a_i - 3) (Abaqus convention) is not Drucker-stable,
    or None. In log strains e1, e2 (e3 = -e1 - e2) Drucker's d(sigma):d(eps) > 0 is the positive definiteness of the
    Hessian of W(e1, e2), sum_i 2 mu_i [[a + c, c], [c, b + c]] with a = l1^a_i, b = l2^a_i, c = l3^a_i; so every
    mu_i > 0 is sufficient, and a law with a negative term is checked on a grid of (e1, e2)."""
    if all(m > 0.0 for m in mu):
        return None
    e = math.log(stretch)
    grid = [-e + 2.0 * e * k / (n - 1) for k in range(n)]
    for e1, e2 in itertools.product(grid, grid):
        e3 = -e1 - e2
        if abs(e3) > e + 1e-12:
            continue
        h11 = h22 = h12 = 0.0
        for m, a in zip(mu, alpha):
            ea, eb, ec = math.exp(a * e1), math.exp(a * e2), math.exp(a * e3)
            h11 += 2.0 * m * (ea + ec)
            h22 += 2.0 * m * (eb + ec)
            h12 += 2.0 * m * ec
        if h11 <= 0.0 or h11 * h22 - h12 * h12 <= 0.0:
            return math.exp(e1), math.exp(e2), math.exp(e3)
    return None


class PronyTerm(_Strict):
    """One term of a Prony series on the isochoric stress: relative modulus g (of the instantaneous one) relaxing
    with time constant tau_s (s)."""

    g: float = Field(gt=0.0, lt=1.0)
    """Relative modulus of the term (fraction of the instantaneous isochoric modulus)."""
    tau_s: float = Field(gt=0.0, le=1e6)
    """Relaxation time (s)."""


class Layer(_Strict):
    """One skin layer: an isochoric law plus a volumetric energy U(J) = kappa/4 (J^2 - 1 - 2 ln J).

    ``law = "ogden"`` (default): W = sum_i 2 mu_i / alpha_i^2 (l1^a_i + l2^a_i + l3^a_i - 3), with l_k the
    isochoric principal stretches; sum_i mu_i is then the initial shear modulus. ``law = "demiray"``:
    W = mu/(2 b) (exp(b (I1 - 3)) - 1), strain stiffening, with one ``mu_MPa`` and ``stiffening`` = b
    (:mod:`skinfem.demiray`).
    ``prony`` (optional): finite-strain viscoelasticity on the isochoric part (see :mod:`skinfem.viscoelastic`);
    the Ogden moduli are then the instantaneous ones, the long-term ones are (1 - sum g) times them.
    ``name`` is an identifier (history columns are named by it); ``label`` free text for people.
    The law must be Drucker-stable for isochoric stretches 1/5 ... 5 (:func:`drucker_instability`; every
    mu_i > 0 suffices, whatever the sign of alpha_i) with a bulk modulus of 2/3 ... 1e5 times sum mu_i.
    """

    name: str = Field(min_length=1, max_length=40)
    """Identifier of the layer (names history columns such as max_von_mises_MPa_<name>)."""
    label: str | None = Field(default=None, min_length=1, max_length=80)
    """Free text for people, e.g. 'stratum corneum (Geerligs 2011)'."""
    thickness_mm: float = Field(gt=0.0, le=MAX_LAYER_MM)
    """Thickness (mm)."""
    law: Literal["ogden", "demiray"] = "ogden"
    """Isochoric law: 'ogden' (N-term, Abaqus convention) or 'demiray' (exponential, stiffening)."""
    mu_MPa: list[float] = Field(min_length=1, max_length=6)
    """Ogden moduli mu_i (MPa; their sum is the initial shear modulus), or Demiray's one mu."""
    alpha: list[float] | None = Field(default=None, min_length=1, max_length=6)
    """Ogden exponents alpha_i (as many as mu_MPa; none for Demiray)."""
    stiffening: float | None = Field(default=None, gt=0.0, le=100.0)
    """Demiray's stiffening b (-); none for Ogden."""
    bulk_modulus_MPa: float | None = Field(default=None, gt=0.0, le=MAX_BULK_TO_SHEAR * MAX_MODULUS_MPA)
    """Bulk modulus kappa (MPa); default 20 x the initial shear modulus (nu = 0.475)."""
    density_t_per_mm3: float = Field(default=SKIN_DENSITY, gt=0.0, le=1e-7)
    """Mass density (t/mm^3; 1.1e-9 = 1100 kg/m^3)."""
    prony: list[PronyTerm] = Field(default_factory=list, max_length=6)
    """Prony series of the isochoric stress (finite-strain viscoelasticity); empty: elastic."""

    @field_validator("name")
    @classmethod
    def _identifier(cls, name: str) -> str:
        if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
            raise ValueError("allowed: an identifier (letters, digits and _, not starting with a digit), as it names "
                             "history columns; free text such as 'stratum corneum' goes in label")
        return name

    @model_validator(mode="after")
    def _ogden_terms(self) -> "Layer":
        if self.prony and sum(t.g for t in self.prony) >= 1.0:
            raise ValueError(f"prony: sum of g = {sum(t.g for t in self.prony):.4g} must be < 1 (a positive "
                             "long-term modulus)")
        if self.law == "demiray":
            if len(self.mu_MPa) != 1 or self.alpha is not None or self.stiffening is None:
                raise ValueError(f"law = 'demiray' takes one mu_MPa (initial shear modulus) and stiffening (b), "
                                 f"no alpha: mu_MPa = {self.mu_MPa}, alpha = {self.alpha}, stiffening = "
                                 f"{self.stiffening}")
            if not 0.0 < self.mu_MPa[0] <= MAX_MODULUS_MPA:
                raise ValueError(f"mu_MPa[0] = {self.mu_MPa[0]}: allowed 0 < mu <= {MAX_MODULUS_MPA:g} MPa")
            return self._moduli()
        if self.alpha is None or self.stiffening is not None:
            raise ValueError(f"law = 'ogden' takes mu_MPa and alpha (as many terms), no stiffening: alpha = "
                             f"{self.alpha}, stiffening = {self.stiffening}")
        if len(self.mu_MPa) != len(self.alpha):
            raise ValueError(f"mu_MPa has {len(self.mu_MPa)} terms but alpha has {len(self.alpha)}; they must match")
        for i, (m, a) in enumerate(zip(self.mu_MPa, self.alpha)):
            if a == 0.0 or abs(a) > 50:
                raise ValueError(f"alpha[{i}] = {a}: allowed 0 < |alpha| <= 50")
            if m == 0.0 or abs(m) > MAX_MODULUS_MPA:
                raise ValueError(f"mu_MPa[{i}] = {m}: allowed 0 < |mu| <= {MAX_MODULUS_MPA:g} MPa")
        if self.shear_modulus <= 0.0:
            raise ValueError(f"sum(mu_MPa) = {self.shear_modulus:.6g}: the initial shear modulus must be > 0")
        if (where := drucker_instability(self.mu_MPa, self.alpha)) is not None:
            stretches = ", ".join(f"{x:.3g}" for x in where)
            raise ValueError(f"mu_MPa = {self.mu_MPa}, alpha = {self.alpha}: the Ogden law is not Drucker-stable at "
                             f"the principal stretches ({stretches}); allowed: stable for stretches "
                             f"{1 / STABLE_STRETCH:g} ... {STABLE_STRETCH:g} (every mu_i > 0 is, in the Abaqus "
                             "convention used here)")
        return self._moduli()

    def _moduli(self) -> "Layer":
        ratio = self.bulk_modulus / self.shear_modulus
        if not 2.0 / 3.0 <= ratio <= MAX_BULK_TO_SHEAR:
            raise ValueError(f"bulk_modulus_MPa = {self.bulk_modulus:.6g}: allowed 2/3 ... {MAX_BULK_TO_SHEAR:g} x "
                             f"the initial shear modulus {self.shear_modulus:.6g} MPa (Poisson's ratio 0 ... 0.499995)")
        return self

    @property
    def shear_modulus(self) -> float:
        """Initial shear modulus in MPa (sum of mu_i)."""
        return float(sum(self.mu_MPa))

    @property
    def shear_wave_speed(self) -> float:
        """Small-strain shear wave speed sqrt(mu/rho) in mm/s (instantaneous modulus)."""
        return math.sqrt(self.shear_modulus / self.density_t_per_mm3)

    @property
    def bulk_modulus(self) -> float:
        """Bulk modulus kappa in MPa (default BULK_TO_SHEAR x shear modulus)."""
        return self.bulk_modulus_MPa if self.bulk_modulus_MPa is not None else BULK_TO_SHEAR * self.shear_modulus

    @property
    def youngs_modulus(self) -> float:
        mu, k = self.shear_modulus, self.bulk_modulus
        return 9.0 * k * mu / (3.0 * k + mu)

    @property
    def poisson_ratio(self) -> float:
        mu, k = self.shear_modulus, self.bulk_modulus
        return (3.0 * k - 2.0 * mu) / (2.0 * (3.0 * k + mu))


def _paper_layers() -> list[Layer]:
    """The reference paper's layers (the skin library's ``paper`` set, :mod:`skinfem.skins`)."""
    return [Layer(**fields) for fields in skins.layer_set("paper")]


ModelKind = Literal["axisymmetric", "plane-strain", "quarter", "half"]


class Skin(_Strict):
    """Layered skin block: a cylinder (3D, 2D axisymmetric) or a rectangle (plane strain), top surface at z = 0."""

    model: ModelKind = "axisymmetric"
    """Model kind: 'axisymmetric' (r-z), 'plane-strain' (a blade), 'quarter' or 'half' (3D)."""
    radius_mm: float = Field(default=0.3, gt=0.0, le=50.0)
    """Radius of the skin cylinder (mm), or half-width of the plane-strain slab."""
    sides: Literal["fixed", "sliding"] = "fixed"
    """The lateral side's support: 'fixed' (no displacement, the paper's cylinder) or 'sliding' (no displacement
    normal to the side, free along it: a symmetry plane, as midway between the needles of an array; plane strain and
    axisymmetry, whose side is a plane or a cylinder about the axis of one displacement component)."""
    layer_set: str | None = None
    """A named layer set of the skin library (skinfem.skins: 'paper', 'forearm') instead of layers."""
    layers: list[Layer] = Field(default_factory=_paper_layers, min_length=1, max_length=8)
    """The layers from the top down (default: the paper's epidermis and dermis)."""

    @model_validator(mode="before")
    @classmethod
    def _named_set(cls, data: Any) -> Any:
        if not isinstance(data, dict) or data.get("layer_set") is None:
            return data
        name = data["layer_set"]
        if name not in skins.SETS:
            raise ValueError(f"layer_set = {name!r}: allowed {', '.join(map(repr, skins.SETS))} (skinfem.skins)")
        if "layers" in data:
            raise ValueError(f"layer_set = {name!r} and layers: give one of them (the set's layers can be "
                             "changed with --set skin.layers.N.field=value)")
        return {**data, "layers": skins.layer_set(name)}

    @field_validator("layers")
    @classmethod
    def _unique_names(cls, layers: list[Layer]) -> list[Layer]:
        names = [layer.name for layer in layers]
        if len(set(names)) != len(names):
            raise ValueError(f"layer names {names} must be unique")
        return layers

    @property
    def depth_mm(self) -> float:
        return float(sum(layer.thickness_mm for layer in self.layers))

    @property
    def layer_bottoms_mm(self) -> list[float]:
        """Depth of each layer's bottom below the top surface (mm), from the top down."""
        return list(itertools.accumulate(layer.thickness_mm for layer in self.layers))

    @property
    def dim(self) -> int:
        return 2 if self.model in ("axisymmetric", "plane-strain") else 3


class LayerFracture(_Strict):
    """Fracture properties of one layer's part of the crack (None: the section's). Symmetry-plane cracks open in
    pure mode I, so only the mode I ones act there; a consumed core uses only the shear toughness."""

    normal_strength_MPa: float | None = Field(default=None, gt=0.0, le=MAX_STRENGTH_MPA)
    """Mode I strength of this layer's part of the crack (MPa)."""
    normal_toughness_J_per_m2: float | None = Field(default=None, gt=0.0, le=MAX_TOUGHNESS)
    """Mode I toughness of this layer's part of the crack (J/m^2)."""
    shear_toughness_J_per_m2: float | None = Field(default=None, gt=0.0, le=MAX_TOUGHNESS)
    """Shear toughness (J/m^2): the consumed core's criterion."""


class Cohesive(_Strict):
    """The cohesive region on the needle axis (a cylinder of ``radius_mm`` x ``depth_mm``, tagged in the mesh; a
    radius equal to the skin's makes the whole symmetry plane a crack candidate) and
    the fracture law on its crack faces: bilinear traction-separation, Benzeggagh-Kenane mixed mode, with the
    reference paper's Table 2 as defaults (G in J/m^2 = 1e-3 N/mm).

    ``enabled``: the crack faces are the model's symmetry plane(s) inside the cylinder (plane strain: the line
    x = 0; half: y = 0; quarter: x = 0, or x = 0 and y = 0 with ``planes = 2``, a cross-shaped crack); the
    axisymmetric model has no crack plane: there the cylinder's core is consumed from the surface down, Gc the shear
    toughness (see :mod:`skinfem.erosion`), by ``core_criterion``: "griffith", the front goes when the energy its
    erosion releases pays Gc for the wall it opens (needs the hybrid analysis), or "local", a cell goes when its own
    strain energy density reaches 2 Gc / radius_mm. With ``mechanism = 'consumed-core'`` the plane-strain model's
    strip |x| < radius_mm is consumed in the same way instead of cracking (Gc / radius_mm). Initial stiffness
    K = stiffness_factor x E_top / h_path unless ``stiffness_N_per_mm3`` is given (a numerical parameter of the
    intrinsic law: large enough that the intact interface adds no visible compliance). ``viscosity_s`` > 0: viscous
    regularisation of the softening (Abaqus' viscosity coefficient, s), off by default. ``layers``: per-layer
    properties by layer name, e.g. ``layers = {dermis = {normal_strength_MPa = 0.05}}`` (the paper uses one law for
    both layers): mode I for a symmetry-plane crack, whose stiffness then scales with the layer's own modulus
    (stiffness_factor x E_layer / h_path) unless ``stiffness_N_per_mm3`` fixes one K for all; the shear toughness
    for the axisymmetric core."""

    radius_mm: float = Field(default=0.025, gt=0.0, le=50.0)
    """Radius of the cohesive cylinder on the needle axis (mm)."""
    depth_mm: float = Field(default=0.8, gt=0.0, le=800.0)
    """Depth of the cohesive cylinder (mm)."""
    enabled: bool = False
    """Whether the skin can break (crack planes, or a consumed core: see ``mechanism``)."""
    planes: int = Field(default=1, ge=1, le=2)
    """Crack planes of the quarter model: 1 (x = 0) or 2 (a cross-shaped crack)."""
    normal_strength_MPa: float = Field(default=0.7333, gt=0.0, le=MAX_STRENGTH_MPA)
    """Mode I strength Tn (MPa); paper Table 2."""
    normal_toughness_J_per_m2: float = Field(default=37.405, gt=0.0, le=MAX_TOUGHNESS)
    """Mode I toughness Gn (J/m^2); paper Table 2."""
    shear_strength_MPa: float = Field(default=0.440, gt=0.0, le=MAX_STRENGTH_MPA)
    """Mode II/III strength Tt (MPa); paper Table 2."""
    shear_toughness_J_per_m2: float = Field(default=33.664, gt=0.0, le=MAX_TOUGHNESS)
    """Mode II/III toughness Gt (J/m^2); paper Table 2."""
    bk_exponent: float = Field(default=1.0, gt=0.0, le=10.0)
    """Benzeggagh-Kenane mixed-mode exponent eta (-)."""
    stiffness_factor: float = Field(default=50.0, gt=0.0, le=1e6)
    """Initial cohesive stiffness K as a multiple of E_top / h_path (-)."""
    stiffness_N_per_mm3: float | None = Field(default=None, gt=0.0, le=MAX_STIFFNESS)
    """Initial cohesive stiffness K (N/mm^3), instead of stiffness_factor."""
    viscosity_s: float = Field(default=0.0, ge=0.0, le=1e3)  # viscous regularisation of the softening; 0 = off
    """Viscous regularisation of the softening (s); 0 = off."""
    layers: dict[str, LayerFracture] = Field(default_factory=dict)
    """Per-layer fracture properties by layer name."""
    mechanism: Literal["auto", "crack-planes", "consumed-core"] = "auto"
    """How the path fails: 'crack-planes' (cohesive cracks on the symmetry planes), 'consumed-core' (the cells
    within radius_mm of the path eroded: the cylinder's core, axisymmetric or 3D, the plane-strain strip
    |x| < radius_mm), 'auto' (the core in axisymmetry, crack planes otherwise)."""
    core_criterion: Literal["local", "nonlocal", "griffith"] = "local"
    """Consumed core: 'local' (each cell's energy density), 'nonlocal' (the energy density averaged over
    core_length_mm) or 'griffith' (energy release)."""
    core_length_mm: float | None = Field(default=None, gt=0.0, le=50.0)
    """The nonlocal criterion's averaging length l (mm): a property of the process zone, resolved by the path's
    cells; None: half of radius_mm."""
    notch_depth_mm: float = Field(default=0.0, ge=0.0, le=800.0)
    """A traction-free cut on the crack plane from the surface down to this depth (mm) at the start, as the notch
    of a fracture test (0: none). Symmetry-plane cracks only."""

    @property
    def core_length(self) -> float:
        """The nonlocal criterion's averaging length (mm)."""
        return self.core_length_mm if self.core_length_mm is not None else 0.5 * self.radius_mm


class Needle(_Strict):
    """Rigid needle. ``rounded-cone``: a cone whose tip is a spherical cap of radius tip_radius tangent to the
    flanks; ``frustum``: a truncated cone with a flat tip of radius tip_radius. Both reach base_radius at
    ``length_mm`` above the tip. The needle axis is the skin axis (x = y = 0). The skin sees it rigid; its
    material sets the safety margins the run summary reports (buckling, compressive failure)."""

    shape: Literal["rounded-cone", "frustum"] = "rounded-cone"
    """'rounded-cone' (spherical tip tangent to the flanks) or 'frustum' (flat tip)."""
    tip_radius_mm: float = Field(default=0.020, gt=0.0, le=1.0)
    """Tip radius (mm)."""
    base_radius_mm: float = Field(default=0.100, gt=0.0, le=5.0)
    """Radius of the needle at length_mm above the tip (mm); = tip_radius_mm: a rounded cylinder."""
    length_mm: float = Field(default=0.600, gt=0.0, le=20.0)
    """Needle length (mm)."""
    initial_gap_mm: float = Field(default=0.0, ge=0.0, le=1.0)
    """Height of the tip above the skin at t = 0 (mm)."""
    backing_radius_mm: float | None = Field(default=None, gt=0.0, le=50.0)
    """The patch backing the needle stands on: a rigid flat disk of this radius (mm; a strip of this half-width in
    plane strain) through the needle's base, length_mm above the tip, moving with it; the skin's top meets it once
    the needle is in to its base. Its force is part of the needle force, and apart in ``backing_force_N``. None:
    no backing."""
    material: Literal["stainless-steel", "silicon", "PLA", "PGA", "PVP", "CMC"] | None = None
    """The needle's material, for its safety margins in the run summary (skinfem.buckling); none: every one."""
    youngs_modulus_GPa: float | None = Field(default=None, gt=0.0, le=1500.0)
    """The needle material's Young's modulus (GPa), instead of the material's typical value."""
    compressive_strength_MPa: float | None = Field(default=None, gt=0.0, le=20000.0)
    """The needle material's compressive strength (MPa), instead of the material's typical value."""

    @model_validator(mode="after")
    def _geometry(self) -> "Needle":
        cylinder = self.shape == "rounded-cone" and self.tip_radius_mm == self.base_radius_mm
        if self.tip_radius_mm >= self.base_radius_mm and not cylinder:
            raise ValueError(
                f"tip_radius_mm = {self.tip_radius_mm} must be < base_radius_mm = {self.base_radius_mm} (or equal to "
                f"it for a rounded-cone: a cylinder with a hemispherical tip)")
        if self.shape == "rounded-cone" and self.length_mm <= self.tip_radius_mm * 1.01:
            raise ValueError(f"length_mm = {self.length_mm} must exceed the tip radius {self.tip_radius_mm}")
        if self.backing_radius_mm is not None and self.backing_radius_mm <= self.base_radius_mm:
            raise ValueError(f"backing_radius_mm = {self.backing_radius_mm} must be > base_radius_mm = "
                             f"{self.base_radius_mm} (the backing holds the needle's base)")
        own = [k for k in ("youngs_modulus_GPa", "compressive_strength_MPa") if getattr(self, k) is not None]
        if len(own) == 1 and self.material is None:
            raise ValueError(f"{own[0]} without the other or a material: give both, or a material to complete it")
        return self


class _Motion(_Strict):
    """What both drives share: the run ends at final_time_s or when the tip has travelled final_depth_mm, whichever
    comes first."""

    drive: Literal["velocity", "impact"]
    """'velocity' (prescribed) or 'impact' (a mass moving under the skin's force)."""
    final_time_s: float | None = Field(default=None, gt=0.0, le=1e5)
    """End time (s); needed for an impact."""
    final_depth_mm: float | None = Field(default=0.1, gt=0.0, le=20.0)
    """Largest needle travel (mm): the run ends there."""


class PrescribedMotion(_Motion):
    """``drive = "velocity"``: the needle moves along -z at a prescribed velocity, ramped linearly from 0 over
    ramp_time_s, then constant (velocity_mm_per_s)."""

    drive: Literal["velocity"] = "velocity"
    """'velocity' (prescribed) or 'impact' (a mass moving under the skin's force)."""
    velocity_mm_per_s: float = Field(default=0.36, gt=0.0, le=1e5)
    """Prescribed needle speed after the ramp (mm/s)."""
    ramp_time_s: float = Field(default=0.1, ge=0.0, le=1e4)
    """Time over which the speed ramps up linearly from 0 (s)."""

    @model_validator(mode="after")
    def _an_end(self) -> "PrescribedMotion":
        if self.final_time_s is None and self.final_depth_mm is None:
            raise ValueError("set final_time_s or final_depth_mm (neither is set)")
        return self

    @property
    def speed(self) -> float:
        """Characteristic needle speed (mm/s): the prescribed velocity."""
        return self.velocity_mm_per_s

    def travel(self, t: float) -> float:
        """Needle travel in mm at time t in s."""
        v, tr = self.velocity_mm_per_s, self.ramp_time_s
        if tr > 0.0 and t < tr:
            return 0.5 * v * t * t / tr
        return v * (t - 0.5 * tr)

    def velocity(self, t: float) -> float:
        """Prescribed needle velocity in mm/s at time t in s (the derivative of :meth:`travel`)."""
        v, tr = self.velocity_mm_per_s, self.ramp_time_s
        return v * t / tr if tr > 0.0 and t < tr else v

    def time_at_travel(self, d: float) -> float:
        v, tr = self.velocity_mm_per_s, self.ramp_time_s
        if tr > 0.0 and d < 0.5 * v * tr:
            return math.sqrt(2.0 * d * tr / v)
        return d / v + 0.5 * tr

    @property
    def end_time(self) -> float:
        times = [t for t in (self.final_time_s,) if t is not None]
        if self.final_depth_mm is not None:
            times.append(self.time_at_travel(self.final_depth_mm))
        return min(times)

    @property
    def max_travel(self) -> float:
        """Largest needle travel (mm) the run can reach."""
        return self.travel(self.end_time)


class ImpactMotion(_Motion):
    """``drive = "impact"``: a rigid needle (or patch) of mass needle_mass_mg, starting with
    impact_velocity_mm_per_s and pushed by a constant drive_force_N, moves under the skin's contact force
    (:mod:`skinfem.impact`); it needs final_time_s, and final_depth_mm bounds its travel (it also ends when the
    needle has rebounded clear of the skin). In plane strain the mass and the drive force are per mm of blade, like
    the forces."""

    drive: Literal["impact"]
    """'velocity' (prescribed) or 'impact' (a mass moving under the skin's force)."""
    needle_mass_mg: float = Field(default=1.0, gt=0.0, le=1e6)  # the paper's needle: 1 mg
    """Mass of the needle or patch (mg; per mm of blade in plane strain)."""
    impact_velocity_mm_per_s: float = Field(default=1000.0, ge=0.0, le=1e5)
    """Initial needle speed (mm/s)."""
    drive_force_N: float = Field(default=0.0, ge=0.0, le=1e3)
    """Constant force pushing the needle (N; per mm of blade in plane strain)."""

    @model_validator(mode="after")
    def _an_end(self) -> "ImpactMotion":
        if self.final_time_s is None:
            raise ValueError("drive = 'impact' needs final_time_s (the travel is an outcome, not an input)")
        if self.final_depth_mm is None:
            raise ValueError("drive = 'impact' needs final_depth_mm (the largest travel allowed)")
        if self.impact_velocity_mm_per_s == 0.0 and self.drive_force_N == 0.0:
            raise ValueError("drive = 'impact' with impact_velocity_mm_per_s = 0 and drive_force_N = 0: "
                             "nothing moves the needle")
        return self

    @property
    def needle_mass(self) -> float:
        """Needle mass in t (1 mg = 1e-9 t)."""
        return self.needle_mass_mg * 1e-9

    @property
    def speed(self) -> float:
        """Characteristic needle speed (mm/s): the impact velocity."""
        return self.impact_velocity_mm_per_s

    @property
    def end_time(self) -> float:
        assert self.final_time_s is not None, "checked"
        return self.final_time_s

    @property
    def max_travel(self) -> float:
        """Largest needle travel (mm) the run can reach."""
        assert self.final_depth_mm is not None, "checked"
        return self.final_depth_mm


def _drive(value: Any) -> str:
    """The motion's tag: its ``drive`` ('velocity' when not given)."""
    drive = value.get("drive", "velocity") if isinstance(value, dict) else getattr(value, "drive", "velocity")
    return drive if drive in ("velocity", "impact") else "invalid"


#: How the needle moves along -z: prescribed (:class:`PrescribedMotion`) or an impact (:class:`ImpactMotion`),
#: told apart by ``drive``.
Motion = Annotated[Annotated[PrescribedMotion, Tag("velocity")] | Annotated[ImpactMotion, Tag("impact")],
                   Discriminator(_drive, custom_error_type="invalid_drive",
                                 custom_error_message="Input should be 'velocity' or 'impact'")]


class Contact(_Strict):
    """Penalty contact between the analytic needle and the skin surfaces it touches (the top surface, the crack
    faces, the walls of an eroded hole), with Coulomb friction.

    The penalty (N/mm^3) is penalty_factor x E_top / h, with E_top the Young's modulus of the top layer and h the
    mesh size at the needle path, unless penalty_N_per_mm3 is given explicitly. ``friction_coefficient``: Coulomb's
    mu between needle and skin (0: frictionless; needle-tissue values 0.12-0.34, dry skin about 0.5, see the docs),
    with an elastic stick: a point slides once its elastic slip reaches ``friction_slip_mm`` (default 1 % of the
    path's mesh size) and carries its stick's traction from step to step (a return map, see :mod:`skinfem.friction`).
    ``enforcement``: "penalty", the pressure is k x the penetration, so the penetration grows with the pressure and
    the result depends on k; "augmented-lagrangian", the pressure is lambda + k x the penetration, with lambda the
    pressure at each surface node of the last accepted step (an Uzawa update after each step, and passes within a
    step while a node is deeper than ``penetration_tolerance_mm`` in the needle), so the penetration is held to that
    tolerance and the result no longer depends on k (see :mod:`skinfem.contact`)."""

    penalty_factor: float = Field(default=50.0, gt=0.0, le=1e6)
    """Contact penalty as a multiple of E_top / h_path (-)."""
    penalty_N_per_mm3: float | None = Field(default=None, gt=0.0, le=MAX_STIFFNESS)
    """Contact penalty (N/mm^3), instead of penalty_factor."""
    friction_coefficient: float = Field(default=0.0, ge=0.0, le=2.0)
    """Coulomb friction coefficient between needle and skin (-); 0 = frictionless."""
    friction_slip_mm: float | None = Field(default=None, gt=0.0, le=0.01)
    """Elastic slip at which a sticking point starts to slide (mm): the stick's compliance; default 1 % of h_path."""
    enforcement: Literal["penalty", "augmented-lagrangian"] = "penalty"
    """How contact is enforced: 'penalty' (p = k x penetration) or 'augmented-lagrangian' (p = lambda + k x
    penetration, lambda updated each accepted step)."""
    penetration_tolerance_mm: float | None = Field(default=None, gt=0.0, le=0.01)
    """Augmented Lagrangian: within a step, lambda is updated and the step solved again while a node is deeper than
    this in the needle (mm); default 2 % of the tip radius."""


class Mesh(_Strict):
    """gmsh mesh controls. Size ``size_path_mm`` within ``fine_radius_mm`` of the needle path (the axis from the top
    surface down to the final depth), growing by ``growth`` mm per mm of distance up to ``size_far_mm``.
    ``size_tip_mm`` (optional, <= size_path_mm) refines the zone the tip crosses first: within
    ``tip_zone_radius_mm`` of the axis, from the top surface down to ``tip_zone_depth_mm``, growing back to the path
    size at the same rate. ``refine`` divides the three sizes (the one refinement knob); ``growth`` is a slope and is
    not divided, so between ``fine_radius_mm`` and the far size the cells shrink by less than ``refine`` (divide
    ``growth`` by the same factor to refine the whole size field). ``degree``: Lagrange degree of the displacement.
    ``quadrature_degree``: the rule of the strain energy, the material points and the Prony variables; by default
    2(k-1) (1 for k = 1), which integrates the small-strain stiffness of straight-sided cells exactly (for P2
    tetrahedra the 4-point rule of Abaqus' C3D10). ``volumetric_integration = "reduced"`` integrates the volumetric
    energy with a rule of degree 2(k-1) where the isochoric rule is higher (selective reduced integration).
    ``ogden_evaluation``: ``"pointwise"`` computes the isochoric Ogden stress and tangent at the quadrature points
    by a spectral decomposition and passes them to the forms as data (:mod:`skinfem.material_points`);
    ``"symbolic"`` lets UFL differentiate the closed-form eigenvalues (the same results to roundoff, except that
    its tangent is wrong where exactly two principal stretches coincide; a Jacobian kernel about twice as costly)."""

    size_path_mm: float = Field(default=0.004, gt=0.0, le=1.0)
    """Element size along the needle path (mm)."""
    size_far_mm: float = Field(default=0.06, gt=0.0, le=10.0)
    """Element size far from the path (mm)."""
    fine_radius_mm: float = Field(default=0.05, gt=0.0, le=50.0)
    """Radius around the path meshed at size_path_mm (mm)."""
    size_tip_mm: float | None = Field(default=None, gt=0.0, le=1.0)
    """Element size of the zone the tip crosses first (mm); none: the path size."""
    tip_zone_radius_mm: float = Field(default=0.03, gt=0.0, le=50.0)
    """Radius of the tip zone (mm)."""
    tip_zone_depth_mm: float = Field(default=0.12, gt=0.0, le=100.0)
    """Depth of the tip zone (mm)."""
    growth: float = Field(default=0.3, gt=0.0, le=5.0)
    """Growth of the element size with distance from the path (mm per mm)."""
    refine: float = Field(default=1.0, ge=0.125, le=16.0)
    """Divides size_path_mm, size_far_mm and size_tip_mm: the one refinement knob (-)."""
    degree: int = Field(default=2, ge=1, le=3)
    """Lagrange degree of the displacement (1-3)."""
    volumetric_integration: Literal["reduced", "full"] = "reduced"
    """'reduced' (selective reduced integration of the volumetric energy) or 'full'."""
    ogden_evaluation: Literal["pointwise", "symbolic"] = "pointwise"
    """'pointwise' (stress and tangent at the quadrature points) or 'symbolic' (UFL)."""
    quadrature_degree: int | None = Field(default=None, ge=1, le=8)
    """Quadrature degree of the strain energy, the material points and the Prony variables (1-8); default 2(k-1)."""

    @property
    def h_path(self) -> float:
        return self.size_path_mm / self.refine

    @property
    def h_tip(self) -> float:
        """Size in the tip zone (mm); the path size when no tip zone is set."""
        return self.h_path if self.size_tip_mm is None else self.size_tip_mm / self.refine

    @property
    def h_far(self) -> float:
        return max(self.size_far_mm / self.refine, self.h_path)


class Solver(_Strict):
    """Analysis type, time stepping and PETSc options (passed to our SNES under its own prefix).

    ``analysis = "auto"`` chooses from the scene's inertia estimates (:mod:`skinfem.regime`): quasi-static, dynamic
    (impact, fast needle) or, for a slow needle with a crack, hybrid; the choice and the estimates are written with
    the outputs. ``"hybrid"``: quasi-static steps, and only a step quasi-static Newton cannot take (a crack's
    snap-through) crossed by ``snap`` (:mod:`skinfem.hybrid`). Rayleigh damping
    C = rayleigh_mass_per_s M + rayleigh_stiffness_s K0 (K0: the skin's small-strain stiffness) acts in dynamic
    runs; off by default."""

    analysis: Literal["auto", "quasi-static", "dynamic", "hybrid"] = "auto"
    """'auto' (chosen from the inertia estimates), 'quasi-static', 'dynamic' or 'hybrid'."""
    # how a hybrid analysis crosses a snap (skinfem.hybrid): the only one that crosses the 3D snap in useful time
    snap: Literal["inertia", "relaxation", "dynamic-relaxation"] = "dynamic-relaxation"
    """How a hybrid analysis crosses a snap: 'inertia', 'relaxation' or 'dynamic-relaxation'."""
    rayleigh_mass_per_s: float = Field(default=0.0, ge=0.0, le=1e9)
    """Rayleigh damping: mass-proportional coefficient (1/s)."""
    rayleigh_stiffness_s: float = Field(default=0.0, ge=0.0, le=1.0)
    """Rayleigh damping: stiffness-proportional coefficient (s)."""
    scheme: Literal["newmark", "generalized-alpha"] = "generalized-alpha"
    """Dynamic time integration: 'newmark' (average acceleration) or 'generalized-alpha'."""
    rho_infinity: float = Field(default=0.5, ge=0.0, le=1.0)
    """Generalized-alpha spectral radius at infinite frequency (1: no numerical damping)."""
    dt_initial_s: float | None = Field(default=None, gt=0.0, le=1e4)
    """First time step (s); default end time / 25."""
    dt_min_s: float = Field(default=1e-9, ge=1e-15, le=1e4)
    """Smallest time step before a run stops (s)."""
    dt_max_s: float | None = Field(default=None, gt=0.0, le=1e4)
    """Largest time step (s); default end time / 10."""
    max_travel_per_step_mm: float | None = Field(default=None, gt=0.0, le=1.0)
    """Largest needle travel per step (mm): bounds the step by the needle speed, with dt_max_s."""
    max_cutbacks: int = Field(default=40, ge=0, le=60)  # per step; dt_min_s is the real floor
    """Cutbacks allowed per step."""
    cutback: Literal["halving", "accelerating"] = "halving"
    """How a failed attempt shortens the step: 'halving', or 'accelerating', the k-th failure of a step cutting it
    by 2^k (1/2, 1/8, 1/64, ...: a snap that needs 2^-15 of the step is reached in 5 attempts instead of 15, at most
    2^(k-1) shorter than halving would have found)."""
    easy_iterations: int = Field(default=5, ge=1, le=50)
    """A step with at most this many Newton iterations lets the next grow (by step_growth)."""
    step_growth: float = Field(default=1.5, gt=1.0, le=4.0)
    """The factor by which an easy step lets the next grow (-): after a snap's cut-backs the step climbs back by it."""
    recall_snap_step: bool = False
    """A failed step retries at once with the step that crossed the last snap, instead of halving down to it."""
    max_iterations: int = Field(default=25, ge=2, le=500)
    """Newton iterations per solve."""
    line_search: Literal["backtracking", "secant", "full-or-secant"] = "backtracking"
    """Newton's line search: 'backtracking' (PETSc's bt), 'secant' (PETSc's l2: three residuals an iteration; finds
    the step where a stiffening skin makes the full step overshoot and backtracking creep) or 'full-or-secant' (the
    full step where it passes Armijo's test, at one residual, else the secant's: skinfem.line_search). A line search
    type named in petsc_options is refused beside a line_search other than 'backtracking'."""
    locate_erosion: Literal["off", "first", "every"] = "off"
    """Land a consumed core's onset of erosion at a step's end: 'first' (the breakthrough), 'every' (each front's),
    'off' (the onset falls within the step that passes it, the breakthrough then known to a step's travel). A step
    that takes the front past its criterion is taken again shorter (skinfem.erosion.ErosionOnset); quasi-static and
    dynamic analyses, local and nonlocal criteria."""
    stall_iterations: int = Field(default=0, ge=0, le=500)
    """A Newton solve whose residual norm has not halved over this many iterations is given up and its step cut
    back (0: off; each failed solve then runs to max_iterations)."""
    rtol: float = Field(default=1e-9, gt=0.0, lt=1.0)
    """Relative tolerance on the residual norm."""
    atol: float = Field(default=1e-10, gt=0.0, le=1.0)
    """Absolute tolerance on the residual norm (N)."""
    linear_solver: Literal["auto", "direct", "iterative"] = "auto"
    """'auto' (MUMPS while its factorisation fits in half the free memory, MUMPS out of core, its factors on disk,
    while that fits, GMRES + GAMG beyond: skinfem.linear), 'direct' or 'iterative'; PETSc options naming a KSP or PC
    type win."""
    factorisation: Literal["auto", "reused", "every-iteration"] = "auto"
    """'reused': the last factorisation preconditions GMRES until a solve needs more than refactor_krylov
    iterations; 'every-iteration': a direct solve with a new factorisation at every Newton iteration; 'auto':
    reused in 3D from 30 000 DOFs, where a factorisation costs many triangular solves (skinfem.linear)."""
    refactor_krylov: int = Field(default=10, ge=1, le=50)
    """Krylov iterations of a linear solve above which the next Jacobian is factorised again (-)."""
    petsc_options: dict[str, str | int | float | bool] = Field(default_factory=dict)
    """PETSc options of the nonlinear solver (names without the dash), checked before meshing."""


class Output(_Strict):
    """What a run writes. ``interval_s``: XDMF output times (hit exactly by the stepper); None = every step.
    Checkpoints (for ``skinfem run --resume DIR``, :mod:`skinfem.checkpoint`): every ``checkpoint_steps`` steps
    (0: by wall time only) and, if set, whenever ``checkpoint_wall_s`` seconds have passed since the last one."""

    interval_s: float | None = Field(default=None, gt=0.0, le=1e5)
    """Time between field outputs (s); none: every step."""
    xdmf: bool = True
    """Write the fields (fields.xdmf, one file per output under fields/)."""
    plots: bool = True
    """Write force_depth.png and energy.png."""
    render: bool = True
    """Write deformed.png: the deformed skin as a cross-section through the needle axis (in 3D also deformed_3d.png,
    the view mirrored to the whole skin)."""
    animation: bool = False
    """Also write insertion.gif: that cross-section at every field output (a frame costs about 1 s)."""
    checkpoint_steps: int = Field(default=1, ge=0, le=1000000)
    """Write a checkpoint every this many steps (0: by wall time only)."""
    checkpoint_wall_s: float | None = Field(default=None, gt=0.0, le=1e6)
    """Also write one whenever this many wall seconds have passed (s)."""


class Scene(_Strict):
    """A whole simulation, validated. Construct with :func:`load_scene` or ``Scene(**dict)``."""

    title: str = Field(default="skinfem scene", max_length=200)
    """Title of the plots and the log."""
    skin: Skin = Field(default_factory=Skin)
    """The skin: model kind, size and layers."""
    cohesive: Cohesive = Field(default_factory=Cohesive)
    """Fracture of the skin."""
    needle: Needle = Field(default_factory=Needle)
    """The rigid needle."""
    motion: Motion = Field(default_factory=PrescribedMotion)
    """How the needle moves."""
    contact: Contact = Field(default_factory=Contact)
    """Needle-skin contact."""
    mesh: Mesh = Field(default_factory=Mesh)
    """Mesh controls."""
    solver: Solver = Field(default_factory=Solver)
    """Analysis, time stepping and PETSc options."""
    output: Output = Field(default_factory=Output)
    """What a run writes."""

    @model_validator(mode="after")
    def _consistent(self) -> "Scene":
        from . import physics  # the cohesive laws the scene implies must be buildable (checked before meshing)
        from . import regime  # the analysis 'auto' chooses (a located onset needs one that erodes between steps)

        skin, needle, mesh, motion = self.skin, self.needle, self.mesh, self.motion
        depth = skin.depth_mm
        end_travel = motion.max_travel - needle.initial_gap_mm
        if end_travel >= depth:
            raise ValueError(f"motion: final tip travel {end_travel:.4g} mm must be < skin depth {depth:.4g} mm")
        if end_travel >= needle.length_mm and needle.backing_radius_mm is None:
            raise ValueError(f"motion: final tip travel {end_travel:.4g} mm must be < needle.length_mm = "
                             f"{needle.length_mm} (the needle's base would enter the skin; needle.backing_radius_mm "
                             f"models the patch backing that meets it)")
        if skin.sides == "sliding" and skin.dim == 3:
            raise ValueError(f"skin.sides = 'sliding' with skin.model = {skin.model!r}: allowed in 'axisymmetric' and "
                             "'plane-strain' (the 3D side is a cylinder, not a plane of one displacement component)")
        if needle.base_radius_mm >= skin.radius_mm:
            raise ValueError(f"needle.base_radius_mm = {needle.base_radius_mm} must be < skin.radius_mm = "
                             f"{skin.radius_mm}")
        if mesh.h_path > needle.tip_radius_mm:
            raise ValueError(f"mesh: size at the path {mesh.h_path:.4g} mm (size_path_mm/refine) must be <= "
                             f"needle.tip_radius_mm = {needle.tip_radius_mm} to resolve the tip")
        if mesh.h_tip > mesh.h_path:
            raise ValueError(f"mesh.size_tip_mm = {mesh.size_tip_mm} must be <= size_path_mm = {mesh.size_path_mm} "
                             f"(the tip zone refines the path)")
        if mesh.h_tip < 1e-4 * skin.radius_mm:
            raise ValueError(f"mesh: size at the {'tip' if mesh.size_tip_mm else 'path'} {mesh.h_tip:.3g} mm is "
                             f"finer than sensible (>= {1e-4 * skin.radius_mm:.3g} mm = 1e-4 x skin radius)")
        if min(layer.thickness_mm for layer in skin.layers) < mesh.h_path:
            raise ValueError(f"mesh: size at the path {mesh.h_path:.4g} mm exceeds the thinnest layer")
        if self.needle.backing_radius_mm is not None and self.needle.backing_radius_mm > skin.radius_mm:
            raise ValueError(f"needle.backing_radius_mm = {self.needle.backing_radius_mm} must be <= skin.radius_mm = "
                             f"{skin.radius_mm} (a backing wider than the modelled skin would press its fixed side)")
        if self.cohesive.radius_mm > skin.radius_mm:
            raise ValueError(f"cohesive.radius_mm = {self.cohesive.radius_mm} must be <= skin.radius_mm = "
                             f"{skin.radius_mm} (equal: the whole symmetry plane)")
        if self.cohesive.depth_mm > depth + 1e-12:
            raise ValueError(f"cohesive.depth_mm = {self.cohesive.depth_mm} must be <= skin depth {depth:.4g} mm")
        if self.cohesive.enabled:
            mechanism = self.cohesive.mechanism
            if mechanism == "crack-planes" and skin.model == "axisymmetric":
                raise ValueError("cohesive.mechanism = 'crack-planes' needs a symmetry plane: the axisymmetric model "
                                 "has none (its path fails as a consumed core)")
            core = self.consumes_core  # the fields below: those of the consumed core, or of the crack planes
            unused = ["normal_strength_MPa", "normal_toughness_J_per_m2"] if core else ["shear_toughness_J_per_m2"]
            why = "its consumed core uses the shear toughness only" if core else "a symmetry-plane crack is pure mode I"
            for name, own in self.cohesive.layers.items():
                given = [k for k in unused if getattr(own, k) is not None]
                if given:
                    raise ValueError(f"cohesive.layers.{name}.{given[0]} does not act in skin.model = "
                                     f"{skin.model!r} ({why})")
            criterion = self.cohesive.core_criterion
            if self.cohesive.core_length_mm is not None and criterion != "nonlocal":
                raise ValueError(f"cohesive.core_length_mm = {self.cohesive.core_length_mm} acts with "
                                 f"cohesive.core_criterion = 'nonlocal' only, not {criterion!r}")
            core_only = ("nonlocal", "griffith")  # criteria that decide on a consumed core's cells
            if criterion in core_only and not core:
                raise ValueError(f"cohesive.core_criterion = {criterion!r} acts on a consumed core only (the "
                                 f"axisymmetric model, or cohesive.mechanism = 'consumed-core'), not on the "
                                 f"crack planes of skin.model = {skin.model!r}")
            if criterion == "griffith" and skin.dim == 3:
                raise ValueError(f"cohesive.core_criterion = 'griffith' acts in the axisymmetric and plane-strain "
                                 f"models, not in skin.model = {skin.model!r} (its trial erosions, relaxation solves "
                                 f"of the whole body, are not verified in 3D): use 'local'")
            if criterion == "griffith":
                if self.solver.analysis not in ("auto", "hybrid"):
                    raise ValueError(f"cohesive.core_criterion = 'griffith' needs solver.analysis = 'hybrid' or "
                                     f"'auto' (its trial erosions are static energy balances), not "
                                     f"{self.solver.analysis!r}")
                if self.solver.snap == "inertia":
                    raise ValueError("cohesive.core_criterion = 'griffith' needs solver.snap = 'dynamic-relaxation' "
                                     "or 'relaxation', not 'inertia' (a trial erosion Newton cannot balance is a "
                                     "static snap, crossed by relaxation)")
            if self.cohesive.notch_depth_mm > 0.0:
                if core:
                    raise ValueError("cohesive.notch_depth_mm acts on a symmetry-plane crack, not on a consumed "
                                     "core (the axisymmetric model's, or cohesive.mechanism = 'consumed-core')")
                if self.cohesive.notch_depth_mm >= self.cohesive.depth_mm:
                    raise ValueError(f"cohesive.notch_depth_mm = {self.cohesive.notch_depth_mm} must be < "
                                     f"cohesive.depth_mm = {self.cohesive.depth_mm}")
            if self.cohesive.planes == 2 and skin.model != "quarter":
                raise ValueError(f"cohesive.planes = 2 (cross-shaped crack) needs skin.model = 'quarter', "
                                 f"not {skin.model!r}")
            if self.cohesive.planes == 2 and core:
                raise ValueError("cohesive.planes = 2 (cross-shaped crack) acts on symmetry-plane cracks, not on a "
                                 "consumed core (cohesive.mechanism = 'consumed-core')")
            try:
                physics.cohesive_law(self)
            except ValueError as err:
                raise ValueError(f"cohesive: {err} (cohesive.stiffness_N_per_mm3 or stiffness_factor)") from None
        names = [layer.name for layer in skin.layers]
        for name in self.cohesive.layers:
            if name not in names:
                raise ValueError(f"cohesive.layers: {name!r} is not a skin layer (layers: {', '.join(names)})")
            try:
                physics.cohesive_law(self, name)
            except ValueError as err:
                raise ValueError(f"cohesive.layers.{name}: {err}") from None
        if motion.drive == "impact" and self.contact.enforcement == "augmented-lagrangian":
            raise ValueError("contact.enforcement = 'augmented-lagrangian' with motion.drive = 'impact': the needle's "
                             "own dynamics are not iterated with the multiplier's passes (use 'penalty')")
        if motion.drive == "impact" and self.solver.analysis in ("quasi-static", "hybrid"):
            raise ValueError(f"solver.analysis = {self.solver.analysis!r} with motion.drive = 'impact': an impact "
                             "is dynamic (use 'auto' or 'dynamic')")
        if self.output.interval_s is not None and motion.end_time / self.output.interval_s > MAX_OUTPUTS:
            raise ValueError(f"output.interval_s = {self.output.interval_s} asks for "
                             f"{motion.end_time / self.output.interval_s:.3g} field outputs over the run's "
                             f"{motion.end_time:.4g} s; allowed at most {MAX_OUTPUTS}")
        locate = self.solver.locate_erosion
        if locate != "off":
            if not (self.cohesive.enabled and self.consumes_core):
                raise ValueError(f"solver.locate_erosion = {locate!r} acts on a consumed core (cohesive.enabled with "
                                 f"the axisymmetric model or cohesive.mechanism = 'consumed-core'): use 'off'")
            if self.cohesive.core_criterion == "griffith":
                raise ValueError(f"solver.locate_erosion = {locate!r} acts with cohesive.core_criterion 'local' or "
                                 "'nonlocal', not 'griffith' (whose trial erosions are decided within a step)")
            if regime.estimate(self).analysis == "hybrid":  # requested, or what 'auto' chooses here
                chose = "" if self.solver.analysis == "hybrid" else "solver.analysis = 'auto' chose 'hybrid', "
                raise ValueError(f"solver.locate_erosion = {locate!r} acts with solver.analysis 'quasi-static' or "
                                 f"'dynamic', not 'hybrid' ({chose}which erodes within a step): set "
                                 "solver.analysis = 'dynamic' or 'quasi-static', or locate_erosion = 'off'")
        named = self.solver.petsc_options.get("snes_linesearch_type")
        if named is not None and self.solver.line_search != "backtracking":
            raise ValueError(f"solver.line_search = {self.solver.line_search!r} and solver.petsc_options."
                             f"snes_linesearch_type = {named!r} both name the line search: keep one "
                             "(line_search 'backtracking', 'secant' or 'full-or-secant')")
        if 0 < self.solver.stall_iterations >= self.solver.max_iterations:
            raise ValueError(f"solver.stall_iterations = {self.solver.stall_iterations} must be < "
                             f"solver.max_iterations = {self.solver.max_iterations} to act (0: off)")
        if self.solver.dt_max_s is not None and self.solver.dt_min_s >= self.solver.dt_max_s:
            raise ValueError(f"solver.dt_min_s = {self.solver.dt_min_s} must be < dt_max_s = {self.solver.dt_max_s}")
        return self

    @property
    def consumes_core(self) -> bool:
        """Whether the needle's path fails as a consumed core (see :mod:`skinfem.erosion`), not as crack planes."""
        m = self.cohesive.mechanism
        return m == "consumed-core" or (m == "auto" and self.skin.model == "axisymmetric")

    def to_toml(self) -> str:
        """The resolved scene (every default filled in) as TOML."""
        return _to_toml(self.model_dump(mode="json", exclude_none=True, exclude={"skin": {"layer_set"}}))


class SceneError(ValueError):
    """A scene that does not validate. ``str(err)`` lists every offending field, its value and what is allowed."""


_BOUND_WORDS = {"gt": "greater than", "ge": "greater than or equal to", "lt": "less than",
                "le": "less than or equal to"}


#: The tagged unions of the scene: section -> (its tag field, the model of each tag).
UNIONS: dict[str, tuple[str, dict[str, type[BaseModel]]]] = {
    "motion": ("drive", {"velocity": PrescribedMotion, "impact": ImpactMotion})}


def _untag(e: Any) -> tuple[list, str | None]:
    """An error's location without the tag pydantic puts after a union's section, and that tag."""
    loc = list(e["loc"])
    if loc and loc[0] in UNIONS and len(loc) > 1 and loc[1] in UNIONS[loc[0]][1]:
        return [loc[0], *loc[2:]], str(loc[1])
    return loc, None


def _format_errors(err: ValidationError) -> str:
    lines = []
    for e in err.errors():
        where, tag = _untag(e)
        if e["type"] == "invalid_drive":  # the tag itself: name its field
            field = UNIONS[where[0]][0]
            value = e["input"].get(field) if isinstance(e["input"], dict) else e["input"]
            lines.append(f"  {where[0]}.{field} = {value!r}: {e['msg']}")
            continue
        if e["type"] == "extra_forbidden" and tag is not None and len(where) == 2:
            field, models = UNIONS[where[0]]
            other = [t for t, m in models.items() if t != tag and where[1] in m.model_fields]
            if other:
                lines.append(f"  {where[0]}.{where[1]} = {e['input']!r}: a field of {field} = {other[0]!r}, not of "
                             f"{field} = {tag!r}")
                continue
        loc = ".".join(str(p) for p in where)
        msg = e["msg"].removeprefix("Value error, ")
        bound = next(((k, v) for k, v in e.get("ctx", {}).items() if k in _BOUND_WORDS), None)
        if bound is not None and isinstance(bound[1], (int, float)):  # 1e-15, not 0.000000000000001
            msg = f"Input should be {_BOUND_WORDS[bound[0]]} {bound[1]:g}"
        value = e.get("input")
        shown = "" if isinstance(value, (dict, list)) and e["type"] != "extra_forbidden" else f" = {value!r}"
        if e["type"] == "extra_forbidden":
            lines.append(f"  {loc}{shown}: unknown key (not a field of this section)")
        else:
            lines.append(f"  {loc or 'scene'}{shown if loc else ''}: {msg}")
    return "invalid scene:\n" + "\n".join(lines)


def _parse_value(text: str) -> Any:
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_overrides(data: dict, overrides: list[str]) -> dict:
    """Apply ``section.key=value`` overrides (TOML values; bare words are strings). Layers: ``skin.layers.0.mu_MPa``.
    A path that does not lead to a field (into a number or a string, past the last layer, a section that does not
    exist) raises :class:`SceneError` naming the override."""
    for item in overrides:
        if "=" not in item:
            raise SceneError(f"invalid override {item!r}: expected section.key=value")
        path, text = item.split("=", 1)
        keys = path.strip().split(".")
        if not all(keys):
            raise SceneError(f"invalid override {item!r}: empty key in {path.strip()!r}")
        node: Any = data
        where: list[str] = []
        for k in keys[:-1]:
            node = _child(node, k, where, item)
            where.append(k)
        _set(node, keys[-1], _parse_value(text), where, item)
    return data


def merge_values(data: dict, overrides: dict) -> dict:
    """Apply overrides given as Python values: ``{"needle": {"tip_radius_mm": 0.01}}`` merges into the section,
    ``{"skin.layers.1.mu_MPa": [0.03]}`` sets one field (paths checked as for :func:`apply_overrides`)."""
    for key, value in overrides.items():
        keys = key.split(".")
        if not all(keys):
            raise SceneError(f"invalid override {key!r}: empty key")
        node: Any = data
        for i, k in enumerate(keys[:-1]):
            node = _child(node, k, keys[:i], key)
        last = keys[-1]
        if isinstance(value, dict) and isinstance(node, dict) and isinstance(node.get(last), dict):
            node[last] = _deep_merge(node[last], value)
        else:
            _set(node, last, value, keys[:-1], key)
    return data


def _deep_merge(a: dict, b: dict) -> dict:
    out = dict(a)
    for k, v in b.items():
        out[k] = _deep_merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def _index(node: list, k: str, where: list[str], item: str) -> int:
    if not k.isdigit() or int(k) >= len(node):
        raise SceneError(f"invalid override {item!r}: {'.'.join(where)} has {len(node)} entries, indexed 0 ... "
                         f"{len(node) - 1}, not {k!r}")
    return int(k)


def _child(node: Any, k: str, where: list[str], item: str) -> Any:
    """The entry k of a table or list in an override's path (tables are created on the way)."""
    if isinstance(node, list):
        return node[_index(node, k, where, item)]
    if not isinstance(node, dict):
        raise SceneError(f"invalid override {item!r}: {'.'.join(where)} is a value ({node!r}), not a section")
    if k == "layers" and "layers" not in node and where == ["skin"]:
        node["layers"] = skins.layer_set(node.pop("layer_set", None) or "paper")
    return node.setdefault(k, {})


def _set(node: Any, k: str, value: Any, where: list[str], item: str) -> None:
    if isinstance(node, list):
        node[_index(node, k, where, item)] = value
    elif isinstance(node, dict):
        node[k] = value
    else:
        raise SceneError(f"invalid override {item!r}: {'.'.join(where)} is a value ({node!r}), not a section")


def scene_from_dict(data: dict) -> Scene:
    try:
        return Scene(**data)
    except ValidationError as err:
        raise SceneError(_format_errors(err)) from None


def read_scene_file(path: str | Path) -> dict:
    """The TOML table of a scene file; raises :class:`SceneError` naming what is wrong with the file."""
    path = Path(path)
    name = repr(str(path))
    if not path.exists():
        raise SceneError(f"scene file {name} does not exist")
    if path.is_dir():
        raise SceneError(f"scene file {name} is a directory, not a TOML file")
    if not path.is_file():
        raise SceneError(f"scene file {name} is not a regular file (a device or a pipe?)")
    try:
        raw = path.read_bytes()
    except OSError as err:
        raise SceneError(f"scene file {name} cannot be read: {err.strerror}") from None
    if not raw.strip():
        raise SceneError(f"scene file {name} is empty (omit the file for the default scene)")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise SceneError(f"scene file {name} is not UTF-8 text (byte {err.start}: {raw[err.start:err.start + 1]!r})"
                         ) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise SceneError(f"scene file {name} is not valid TOML: {err}") from None


def load_run_scene(path: str | Path) -> Scene:
    """The ``scene.toml`` a run wrote into its folder (to resume it). One written before the motion became a tagged
    union (2026-12-21) lists both drives' fields, every default filled in: the other drive's fields are dropped where
    they hold their defaults (the run never read them); any other value is refused as in a scene file."""
    data = read_scene_file(path)
    motion = data.get("motion")
    field, models = UNIONS["motion"]
    if isinstance(motion, dict) and (own := models.get(motion.get(field, "velocity"))) is not None:
        for model in models.values():
            for name, f in model.model_fields.items():
                if name not in own.model_fields and name in motion and motion[name] == f.default:
                    del motion[name]
    return scene_from_dict(data)


def load_scene(path: str | Path | None = None, overrides: list[str] | None = None) -> Scene:
    """Read and validate a scene TOML file (None: the defaults), applying ``section.key=value`` overrides."""
    data: dict = read_scene_file(path) if path is not None else {}
    return scene_from_dict(apply_overrides(data, list(overrides or [])))


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def _to_toml(data: dict, prefix: str = "") -> str:
    inline = ("petsc_options",)
    scalars = {k: v for k, v in data.items()
               if (not isinstance(v, dict) or k in inline) and not _is_table_list(v)}
    lines = [f"{k} = {_toml_value(v)}" for k, v in scalars.items()]
    for k, v in data.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict) and k not in inline:
            lines += ["", f"[{name}]", _to_toml(v, name + ".")]
        elif _is_table_list(v):
            for item in v:
                lines += ["", f"[[{name}]]", _to_toml(item, name + ".")]
    return "\n".join(line for line in lines if line is not None).strip("\n") + "\n"


def _is_table_list(v: Any) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)
