"""The structure of the FE track (:class:`TrackStructure`): the ``[track]`` table of a scenario file without its
geometry, irregularities and integration (those are assembled with it into :class:`track_fe.config.TrackConfig`).

Defaults are the paper's Tables 2 (beams) and 3 (spring-dampers), with these documented decisions:

* **Rayleigh damping** (``C = alpha M + beta K`` per beam material): Table 2 prints alpha = 3.98e-4 1/s and
  beta = 0.94 s. With beta = 0.94 s every mode above 0.34 Hz would be overdamped (zeta = 2.95 already at 1 Hz),
  so the two values are read as swapped: **alpha = 0.94 1/s, beta = 3.98e-4 s** (zeta = 2 % at 10 Hz, 6.4 % at
  50 Hz, 13 % at 100 Hz, minimum 1.9 % at 7.7 Hz). Both stay configurable per material
  (see :mod:`track_fe.elements.matrices` for the full table of ratios).
* **Springs** (Table 3 values are per element): two pads per sleeper (one per rail seat, nodes 1-4 and 2-7),
  four ballast springs below each sleeper (nodes 4, 5, 6, 7 to the fixed boundary nodes 9, 10, 11, 12) and four
  between consecutive sleepers (nodes 4..7 of sleeper n-1 to n). Spring properties are given in the element's own
  frame (longitudinal, lateral, vertical) = (xi, eta, zeta); "vertical torsional" is the rotation about zeta.
* **Lumped masses**: the fastening mass (Table 3 "pads" 2.5 kg) on each supported rail node (1, 2); the ballast
  mass (226.41 kg) on the top node of each ballast spring below a sleeper (sleeper nodes 4-7), since the boundary
  nodes are fixed and a mass there would do nothing.
* **Sleeper dimensions** (Figure 3b; monoblock concrete sleeper for Iberian gauge): L = 2.60 m overall length,
  L1 = distance between the rail seats = D (the rail-centroid distance, so that the sleeper is symmetric;
  override with ``L1``), L2 = 0.50 m from the rail seat to the inner ballast-support nodes 5 and 6, and
  ``l`` = rail-centroid height above the rail foot (UIC60: 0.08095 m, EN 13674-1) + pad thickness (0.010 m) + half the
  sleeper height at the rail seat (0.220 m / 2) = 0.20095 m, the distance from the rail node to the sleeper axis.
* **Boundary nodes** 9-12 lie vertically below sleeper nodes 4-7, all four at the level
  ``min(z_4..z_7) - ballast_depth`` (default 0.35 m), i.e. "levelled at a particular height" per cross-section.
* **Absorbing boundaries** (equations 8-9): at both ends every node i = 1, 2, 4, 5, 6, 7 of the end sleeper is
  tied to a fixed node ``b`` beyond it along xi_c by a 6-DOF spring-damper. Rail nodes get Lysmer-type
  dashpots: axial ``c = rho A c_L`` with c_L = sqrt(E/rho); transverse (lateral, vertical) ``c = rho A c_ph``
  with the bending phase speed ``c_ph = (E I / (rho A))^(1/4) sqrt(2 pi f_ref)`` at ``reference_frequency``
  (default 50 Hz; I = I_zz for lateral, I_yy for vertical); torsional dashpots zero; no springs. Sleeper nodes
  4-7 get the ballast-between-sleepers spring and damper (as if one more ballast bay continued the track).
  All values can be overridden.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, make_dataclass
from typing import Any, Literal

import numpy as np

from railcore.strict import ConfigError, from_mapping, param

__all__ = [
    "BeamProperties",
    "SpringProperties",
    "PadProperties",
    "BallastBelowProperties",
    "BallastBetweenProperties",
    "SleeperGeometry",
    "MeshParameters",
    "AbsorbingBoundary",
    "PropertySection",
    "TrackStructure",
    "COMPONENTS",
    "SLEEPER_DEFAULTS",
]

# Rayleigh damping: Table 2 alpha/beta read as swapped (module docstring).
RAYLEIGH_ALPHA = 0.94
RAYLEIGH_BETA = 3.98e-4


@dataclass(frozen=True)
class BeamProperties:
    """Euler-Bernoulli beam material and section (Table 2). Local x along the beam, z towards the orientation node."""

    E: float = param(2.10e11, "Pa", "Young modulus", gt=0.0)
    G: float = param(8.08e10, "Pa", "torsion (shear) modulus", gt=0.0)
    A: float = param(7.67e-3, "m^2", "cross-section area", gt=0.0)
    J: float = param(2.21e-6, "m^4", "torsional constant J_xixi", gt=0.0)
    I_yy: float = param(3.04e-5, "m^4", "second moment I_etaeta (bending in the xi-zeta plane; rail: vertical)", gt=0.0)
    I_zz: float = param(5.12e-6, "m^4", "second moment I_zetazeta (bending in the xi-eta plane; rail: lateral)", gt=0.0)
    rho: float = param(7860.0, "kg/m^3", "density", gt=0.0)
    rayleigh_alpha: float = param(RAYLEIGH_ALPHA, "1/s", "Rayleigh mass coefficient (Table 2 read as swapped)", ge=0.0)
    rayleigh_beta: float = param(RAYLEIGH_BETA, "s", "Rayleigh stiffness coefficient (Table 2 read as swapped)", ge=0.0)


SLEEPER_DEFAULTS = dict(E=3.10e10, G=1.50e10, A=5.6e-2, J=1.71e-3, I_yy=2.60e-4, I_zz=1.67e-4, rho=2750.0)

_SPRING_NAMES = ("long", "lat", "vert")


def _spring_class(name: str, doc: str, k3, kr3, c3, cr3, mass: float, mass_doc: str) -> type:
    """A frozen dataclass of one spring-damper component with Table 3 defaults (k_*, kr_*, c_*, cr_*, lumped_mass)."""
    fields: list[tuple[str, type, Any]] = []
    for prefix, values, unit, what in (
        ("k", k3, "N/m", "translational stiffness"),
        ("kr", kr3, "N m/rad", "torsional stiffness about the"),
        ("c", c3, "N s/m", "translational damping"),
        ("cr", cr3, "N m s/rad", "torsional damping about the"),
    ):
        for axis, v in zip(_SPRING_NAMES, values):
            fields.append((f"{prefix}_{axis}", float, param(float(v), unit, f"{what} {axis} axis", ge=0.0)))
    fields.append(("lumped_mass", float, param(float(mass), "kg", mass_doc, ge=0.0)))

    def k6(self) -> np.ndarray:
        """(6,) stiffnesses (xi, eta, zeta translational in N/m, then torsional in N m/rad), element frame."""
        return np.array([getattr(self, f"{p}_{a}") for p in ("k", "kr") for a in _SPRING_NAMES])

    def c6(self) -> np.ndarray:
        """(6,) dampings (N s/m then N m s/rad), element frame."""
        return np.array([getattr(self, f"{p}_{a}") for p in ("c", "cr") for a in _SPRING_NAMES])

    cls = make_dataclass(name, fields, frozen=True, namespace={"k6": k6, "c6": c6, "__doc__": doc})
    cls.__module__ = __name__
    return cls


PadProperties = _spring_class(
    "PadProperties",
    "Rail pad + fastening (Table 3, per rail seat). Axes: long = rail xi, lat = rail eta, vert = rail zeta.",
    (5.0e7, 5.0e7, 2.5e8), (4.69e5, 8.33e5, 2.6e5), (3.0e4, 3.0e4, 3.0e4), (1.0e2, 1.0e2, 1.0e2),
    2.5, "fastening mass lumped on each supported rail node (nodes 1, 2)",
)
BallastBelowProperties = _spring_class(
    "BallastBelowProperties",
    "Ballast below a sleeper (Table 3, per element, 4 per sleeper at nodes 4-7). Vert = world z, lat = eta_c.",
    (5.5e5, 1.0e7, 6.19e7), (0.0, 0.0, 0.0), (2.94e4, 2.94e4, 2.94e4), (0.0, 0.0, 0.0),
    226.41, "ballast mass lumped on the sleeper node on top of each element (nodes 4-7)",
)
BallastBetweenProperties = _spring_class(
    "BallastBetweenProperties",
    "Ballast between consecutive sleepers (Table 3, per element, nodes 4-7 of sleepers n-1 and n). Long = the "
    "element axis, vert = world z orthogonalized.",
    (3.92e7, 4.05e5, 5.5e5), (0.0, 0.0, 0.0), (2.94e4, 2.94e4, 2.94e4), (0.0, 0.0, 0.0),
    0.0, "unused (no lumped mass for this component)",
)
SpringProperties = PadProperties  # the generic shape of a spring component

#: component names usable in ``[[track.sections]]`` and their classes
COMPONENTS: dict[str, type] = {
    "rail": BeamProperties,
    "sleeper": BeamProperties,
    "pad": PadProperties,
    "ballast_below": BallastBelowProperties,
    "ballast_between": BallastBetweenProperties,
}


@dataclass(frozen=True)
class SleeperGeometry:
    """Sleeper dimensions of Figure 3b (m) and the quantities that give ``l``."""

    L: float = param(2.60, "m", "overall sleeper length (monoblock concrete, Iberian gauge)", gt=0.0)
    L1: float | None = param(None, "m", "distance between the rail seats (nodes 4 and 7); default = D", gt=0.0)
    L2: float = param(0.50, "m", "rail seat to inner ballast-support node (4 -> 5, 7 -> 6)", gt=0.0)
    rail_centroid_height: float = param(0.08095, "m", "rail centroid above the rail foot (UIC60)", ge=0.0)
    pad_thickness: float = param(0.010, "m", "rail pad thickness", ge=0.0)
    height_at_rail_seat: float = param(0.220, "m", "sleeper height at the rail seat", gt=0.0)
    l: float | None = param(None, "m", "rail node to sleeper axis; default = centroid height + pad + height/2", gt=0.0)

    @property
    def l_eff(self) -> float:
        """Distance l (m) from the rail node along -zeta_rail to the sleeper node (equation 3)."""
        if self.l is not None:
            return self.l
        return self.rail_centroid_height + self.pad_thickness + 0.5 * self.height_at_rail_seat


@dataclass(frozen=True)
class MeshParameters:
    """Discretization of the track (section 2.3)."""

    sleeper_spacing: float = param(0.60, "m", "distance between sleepers along the centreline", gt=0.0)
    rail_elements_per_span: int = param(2, "-", "rail beam elements between two sleepers", ge=1, le=50)
    orientation_offset: float = param(1.0, "m", "offset b of the orientation nodes (any non-zero value)", gt=0.0)
    ballast_depth: float = param(0.35, "m", "boundary nodes 9-12 this far below the lowest sleeper node", gt=0.0)
    s_start: float | None = param(None, "m", "first sleeper at or after this arc length; default: geometry start",
                                  ge=0.0)
    s_end: float | None = param(None, "m", "last sleeper at or before this arc length; default: geometry end", gt=0.0)
    sleeper_phase: float = param(0.0, "m", "sleepers at s = sleeper_phase + k * sleeper_spacing", ge=0.0)


@dataclass(frozen=True)
class AbsorbingBoundary:
    """Local absorbing boundaries at both track ends (equations 8-9), see the module docstring for the formulas."""

    enabled: bool = param(True, "-", "add the end spring-dampers")
    length: float = param(0.60, "m", "distance b from the end sleeper to the fixed end nodes", gt=0.0)
    reference_frequency: float = param(50.0, "Hz", "frequency of the bending phase speed for rail dashpots", gt=0.0)
    rail_k6: tuple[float, ...] | None = param(None, "N/m, N m/rad", "override rail-end stiffnesses (6 values)")
    rail_c6: tuple[float, ...] | None = param(None, "N s/m, N m s/rad", "override rail-end dampings (6 values)")
    sleeper_k6: tuple[float, ...] | None = param(None, "N/m, N m/rad", "override sleeper-end stiffnesses (6)")
    sleeper_c6: tuple[float, ...] | None = param(None, "N s/m, N m s/rad", "override sleeper-end dampings (6)")

    def __post_init__(self) -> None:
        for name in ("rail_k6", "rail_c6", "sleeper_k6", "sleeper_c6"):
            v = getattr(self, name)
            if v is not None and (len(v) != 6 or any(x < 0 for x in v)):
                raise ConfigError(f"{name} = {list(v)} must be 6 non-negative numbers "
                                  f"(xi, eta, zeta, rot xi, eta, zeta).")


@dataclass(frozen=True)
class PropertySection:
    """Override of one component's properties on ``s_from <= s < s_to`` (centreline arc length of the section)."""

    s_from: float = param(unit="m", doc="start of the section (centreline arc length)", ge=0.0)
    s_to: float = param(unit="m", doc="end of the section (exclusive)", gt=0.0)
    component: Literal["rail", "sleeper", "pad", "ballast_below", "ballast_between"] = param(
        unit="-", doc="which component the values apply to"
    )
    values: Any = param(default_factory=dict, unit="-", doc="table of the component's fields to override")

    def __post_init__(self) -> None:
        if not self.s_to > self.s_from:
            raise ConfigError(f"s_to = {self.s_to} must be greater than s_from = {self.s_from}.")
        # validate the override keys and values strictly against the component's own fields
        from_mapping(COMPONENTS[self.component], dict(self.values), "values")


@dataclass(frozen=True)
class TrackStructure:
    """Everything of ``[track]`` except the geometry: properties, dimensions, mesh and boundaries."""

    rail: BeamProperties = param(default_factory=BeamProperties, doc="rail beams (UIC60, Table 2)")
    sleeper: BeamProperties = param(
        default_factory=lambda: BeamProperties(**SLEEPER_DEFAULTS), doc="sleeper beams (concrete, Table 2)"
    )
    pad: PadProperties = param(default_factory=PadProperties, doc="rail pads (Table 3)")
    ballast_below: BallastBelowProperties = param(default_factory=BallastBelowProperties, doc="Table 3")
    ballast_between: BallastBetweenProperties = param(default_factory=BallastBetweenProperties, doc="Table 3")
    sleeper_geometry: SleeperGeometry = param(default_factory=SleeperGeometry, doc="Figure 3b dimensions")
    mesh: MeshParameters = param(default_factory=MeshParameters, doc="discretization")
    absorbing: AbsorbingBoundary = param(default_factory=AbsorbingBoundary, doc="end boundaries")
    sections: tuple[PropertySection, ...] = param(default_factory=tuple, doc="arc-length dependent overrides")

    def __post_init__(self) -> None:
        m = self.mesh
        if m.s_start is not None and m.s_end is not None and not m.s_end - m.s_start >= m.sleeper_spacing:
            raise ConfigError(
                f"mesh.s_end = {m.s_end} must exceed mesh.s_start = {m.s_start} by at least one sleeper spacing."
            )

    def component_at(self, component: str, s: np.ndarray) -> tuple[list, np.ndarray]:
        """Distinct property objects of ``component`` and the index (n,) of the one that applies at each s (m).

        Later ``[[track.sections]]`` entries win over earlier ones.
        """
        s = np.asarray(s, dtype=float)
        base = getattr(self, component)
        variants = [base]
        idx = np.zeros(s.shape, dtype=np.int64)
        for sec in self.sections:
            if sec.component != component:
                continue
            variants.append(dataclasses.replace(base, **dict(sec.values)))
            idx[(s >= sec.s_from) & (s < sec.s_to)] = len(variants) - 1
        return variants, idx
