"""A sweep file: a base scenario, the parameters to vary, the analyses to run and the quantities to report.

::

    name = "speed-curve"
    description = "..."
    base = "suburban-short.toml"            # scenario file, relative to this file
    analyses = ["realistic"]                # any of realistic, coupled, simplified, vehicle
    quantities = ["YQ_max", "sumY_max"]     # optional (default: all of scenarios.assessment.QUANTITIES)

    [set]                                   # optional: fixed overrides of the base scenario, by dotted key
    "vehicle.run.s_start" = 185.0

    [[parameter]]                           # full factorial over the list / range parameters
    key = "vehicle.run.speed"               # any scenario key by its dotted path
    start = 11.111111111111111              # a range: num values from start to stop (both included) ...
    stop = 27.77777777777778
    num = 7
    # values = [11.1, 13.9]                 # ... or a list ...
    # low = 0.2, high = 0.4                 # ... or a Latin-hypercube dimension (needs [sample])
    label = "speed (km/h)"                  # optional, plot axis label; scale = 3.6: plotted value factor
    scale = 3.6

    [sample]                                # Latin hypercube of the low/high parameters (scipy.stats.qmc)
    n = 8
    seed = 1

    [irregularities]                        # irregularity seeds: sets track.irregularities.seed
    seeds = [1, 2, 3, 4, 5]

    [assessment]                            # scenarios.assessment.AssessmentSettings
    window = 2.0                            # m, sliding mean
    step = 0.5                              # m, between sliding-mean centres
    quantile = 0.9985
    s_from = 260.0                          # m, assessed wheelset arc-length range (optional)
    s_to = 440.0
    alpha = 1.0                             # Prud'homme factor

The points are the product of the list/range parameters, the Latin-hypercube samples and the seeds. Every point
is built and validated as a whole scenario (:func:`scenarios.config.load_scenario`, and the vehicle case for the
``vehicle`` analysis) by :func:`load_sweep` before anything runs, so an unknown key, a bad dotted path, a NaN or
an out-of-range value anywhere is a :class:`ConfigError` naming the field. Each point has a hash of its scenario
(and of the files the scenario names) and the analyses: the identity that makes a sweep resumable.
"""

from __future__ import annotations

import copy
import itertools
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from railcore.strict import ConfigError, from_mapping, load_toml, param

from .assessment import QUANTITIES, AssessmentSettings
from .sweep_points import absolute_paths, point_hash, set_dotted, validate_point

__all__ = ["ANALYSES", "Parameter", "Sweep", "SweepPoint", "load_sweep"]

ANALYSES = ("realistic", "coupled", "simplified", "vehicle")
#: analyses that railcosim run performs (the others: vehicle = vehicle_mbs.run.run_rigid)
TRACK_ANALYSES = ("simplified", "realistic", "coupled")

_TOP = {"name", "description", "base", "analyses", "quantities", "set", "parameter", "sample", "irregularities",
        "assessment"}
_KEY = re.compile(r"^[A-Za-z0-9_\-]+(\.[A-Za-z0-9_\-]+)*$")


@dataclass(frozen=True)
class _AssessmentTable:
    window: float = param(2.0, "m", "length of the sliding mean (EN 14363: 2 m)", gt=0.0, le=100.0)
    step: float = param(0.5, "m", "distance between sliding-mean centres (EN 14363: 0.5 m)", gt=0.0, le=10.0)
    quantile: float = param(0.9985, "-", "quantile of the sliding means (EN 14363: 99.85 %)", gt=0.0, lt=1.0)
    s_from: float | None = param(None, "m", "start of the assessed wheelset arc-length range", ge=0.0)
    s_to: float | None = param(None, "m", "end of the assessed wheelset arc-length range", ge=0.0)
    alpha: float = param(1.0, "-", "Prud'homme factor (1.0 passenger vehicles, 0.85 freight wagons)",
                         gt=0.0, le=1.0)

    def __post_init__(self) -> None:
        if self.s_from is not None and self.s_to is not None and not self.s_to > self.s_from:
            raise ConfigError(f"s_to = {self.s_to} m must be larger than s_from = {self.s_from} m.")


@dataclass(frozen=True)
class _SampleTable:
    n: int = param(unit="-", doc="number of Latin-hypercube samples", ge=1, le=100000)
    seed: int = param(unit="-", doc="seed of the Latin-hypercube sampler (reproducible samples)", ge=0)


@dataclass(frozen=True)
class Parameter:
    """One swept scenario key: ``kind`` 'values' (a list or a range, ``values``) or 'lhs' (``low``..``high``);
    ``label`` and ``scale`` (plotted value = scale x value) for the plots."""

    key: str
    kind: str
    values: tuple = ()
    low: float = math.nan
    high: float = math.nan
    label: str = ""
    scale: float = 1.0


@dataclass(frozen=True)
class SweepPoint:
    """One point: ``params`` key -> value (incl. ``track.irregularities.seed`` for seeds), its scenario ``doc``
    (paths absolute), ``hash`` (sha256 hex of doc, named files and analyses) and ``id`` (its first 12 digits)."""

    index: int
    params: dict
    doc: dict
    hash: str

    @property
    def id(self) -> str:
        return self.hash[:12]


@dataclass(frozen=True)
class Sweep:
    path: Path
    name: str
    description: str
    base: Path
    analyses: tuple[str, ...]
    quantities: tuple[str, ...]
    parameters: tuple[Parameter, ...]
    seeds: tuple[int, ...]
    assessment: AssessmentSettings
    points: tuple[SweepPoint, ...]

    @property
    def swept_keys(self) -> tuple[str, ...]:
        keys = tuple(p.key for p in self.parameters)
        return keys + (("track.irregularities.seed",) if self.seeds else ())


def _scalar(v: Any, where: str) -> Any:
    if isinstance(v, (bool, int, str)):
        return v
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ConfigError(f"{where} = {v!r} is not a finite number. Give a finite value.")
        return v
    raise ConfigError(f"{where} = {v!r}: a parameter value must be a number, a boolean or a string.")


def _number(tbl: dict, name: str, where: str) -> float:
    v = tbl[name]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        raise ConfigError(f"{where}.{name} = {v!r} must be a finite number.")
    return float(v)


def _parameter(tbl: Any, where: str) -> Parameter:
    if not isinstance(tbl, dict):
        raise ConfigError(f"{where} must be a table ([[parameter]]).")
    kinds = {"values": {"values"}, "range": {"start", "stop", "num"}, "lhs": {"low", "high"}}
    allowed = {"key", "label", "scale"} | set().union(*kinds.values())
    unknown = sorted(set(tbl) - allowed)
    if unknown:
        raise ConfigError(f"unknown key(s) {', '.join(f'{where}.{k}' for k in unknown)}; accepted: "
                          f"{', '.join(sorted(allowed))}.")
    key = tbl.get("key")
    if not isinstance(key, str) or not _KEY.match(key) or "." not in key:
        raise ConfigError(f"{where}.key = {key!r} must be a dotted scenario key such as \"vehicle.run.speed\".")
    w = f"{where} ({key})"
    given = [k for k, names in kinds.items() if names & set(tbl)]
    if len(given) != 1:
        raise ConfigError(f"{w}: give exactly one of values = [...], start/stop/num (a range) or low/high "
                          f"(a Latin-hypercube dimension); got {', '.join(given) or 'none'}.")
    kind = given[0]
    missing = sorted(kinds[kind] - set(tbl))
    if missing:
        raise ConfigError(f"{w}: missing {', '.join(missing)} of the {kind} form.")
    label = tbl.get("label", "")
    if not isinstance(label, str):
        raise ConfigError(f"{w}.label must be a string.")
    scale = _number(tbl, "scale", w) if "scale" in tbl else 1.0
    if not scale > 0:
        raise ConfigError(f"{w}.scale = {scale} must be > 0.")
    if kind == "values":
        vals = tbl["values"]
        if not isinstance(vals, list) or not vals:
            raise ConfigError(f"{w}.values must be a non-empty list.")
        vals = tuple(_scalar(v, f"{w}.values[{i}]") for i, v in enumerate(vals))
        if len(set(vals)) != len(vals):
            raise ConfigError(f"{w}.values = {list(vals)} lists a value twice. Remove the duplicate.")
        return Parameter(key, "values", vals, label=label, scale=scale)
    if kind == "range":
        a, b = _number(tbl, "start", w), _number(tbl, "stop", w)
        n = tbl["num"]
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= 100000:
            raise ConfigError(f"{w}.num = {n!r} must be an integer in [1, 100000].")
        if n > 1 and a == b:
            raise ConfigError(f"{w}: start = stop = {a} with num = {n} gives the same value {n} times.")
        vals = tuple(a + (b - a) * i / (n - 1) for i in range(n)) if n > 1 else (a,)
        return Parameter(key, "values", vals, label=label, scale=scale)
    lo, hi = _number(tbl, "low", w), _number(tbl, "high", w)
    if not hi > lo:
        raise ConfigError(f"{w}: high = {hi} must be larger than low = {lo}.")
    return Parameter(key, "lhs", low=lo, high=hi, label=label, scale=scale)


def load_sweep(path: str | Path, validate: bool = True) -> Sweep:
    """Load and validate a sweep file and every point's scenario (see the module docstring)."""
    path = Path(path)
    doc = load_toml(path)
    unknown = sorted(set(doc) - _TOP)
    if unknown:
        raise ConfigError(f"{path}: unknown top-level key(s) {', '.join(unknown)}; accepted: "
                          f"{', '.join(sorted(_TOP))}.")
    for k in ("name", "description", "base"):
        if k in doc and not isinstance(doc[k], str):
            raise ConfigError(f"{path}: {k} must be a string.")
    if "base" not in doc:
        raise ConfigError(f"{path}: no base = \"SCENARIO.toml\": name the base scenario (relative to {path.parent}).")
    base = (path.parent / doc["base"]).resolve()
    if not base.is_file():
        raise ConfigError(f"{path}: base = {doc['base']!r}: no file {base}.")
    analyses = doc.get("analyses")
    if not isinstance(analyses, list) or not analyses or not all(isinstance(a, str) for a in analyses):
        raise ConfigError(f"{path}: analyses must be a non-empty list of {', '.join(ANALYSES)}.")
    bad = [a for a in analyses if a not in ANALYSES]
    if bad or len(set(analyses)) != len(analyses):
        raise ConfigError(f"{path}: analyses = {analyses}: {'unknown ' + ', '.join(bad) if bad else 'duplicate'}; "
                          f"choose each at most once from {', '.join(ANALYSES)}.")
    analyses = tuple(a for a in ANALYSES if a in analyses)
    quantities = doc.get("quantities", list(QUANTITIES))
    if not isinstance(quantities, list) or not quantities:
        raise ConfigError(f"{path}: quantities must be a non-empty list of {', '.join(QUANTITIES)}.")
    badq = [q for q in quantities if q not in QUANTITIES]
    if badq:
        raise ConfigError(f"{path}: unknown quantit{'ies' if len(badq) > 1 else 'y'} {', '.join(map(str, badq))}; "
                          f"accepted: {', '.join(QUANTITIES)}.")
    try:
        at = from_mapping(_AssessmentTable, doc.get("assessment", {}), "assessment")
        sample = from_mapping(_SampleTable, doc["sample"], "sample") if "sample" in doc else None
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None
    settings = AssessmentSettings(at.window, at.step, at.quantile, at.s_from, at.s_to, at.alpha)
    plist = doc.get("parameter", [])
    if not isinstance(plist, list):
        raise ConfigError(f"{path}: parameter must be an array of tables ([[parameter]]).")
    try:
        params = tuple(_parameter(t, f"parameter[{i}]") for i, t in enumerate(plist))
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None
    keys = [p.key for p in params]
    if len(set(keys)) != len(keys):
        raise ConfigError(f"{path}: a parameter key is swept twice: {keys}.")
    irr = doc.get("irregularities", {})
    if not isinstance(irr, dict) or set(irr) - {"seeds"}:
        raise ConfigError(f"{path}: [irregularities] accepts only seeds = [...] (integers >= 0).")
    seeds = irr.get("seeds", [])
    if (not isinstance(seeds, list) or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0
                                                for s in seeds) or len(set(seeds)) != len(seeds)):
        raise ConfigError(f"{path}: irregularities.seeds = {seeds!r} must be a list of distinct integers >= 0.")
    if "track.irregularities.seed" in keys and seeds:
        raise ConfigError(f"{path}: track.irregularities.seed is both a parameter and [irregularities] seeds.")
    lhs = [p for p in params if p.kind == "lhs"]
    if lhs and sample is None:
        raise ConfigError(f"{path}: parameter(s) {', '.join(p.key for p in lhs)} use low/high (Latin hypercube): "
                          f"add [sample] with n and seed.")
    if sample is not None and not lhs:
        raise ConfigError(f"{path}: [sample] is given but no parameter uses low/high.")
    if not params and not seeds:
        raise ConfigError(f"{path}: nothing is swept: add a [[parameter]] or [irregularities] seeds.")
    fixed = doc.get("set", {})
    if not isinstance(fixed, dict):
        raise ConfigError(f"{path}: [set] must be a table of dotted scenario keys.")
    for k, v in fixed.items():
        if not isinstance(k, str) or not _KEY.match(k) or "." not in k:
            raise ConfigError(f"{path}: set key {k!r} must be a dotted scenario key such as \"vehicle.run.s_start\" "
                              f"(quote it: \"a.b.c\" = value).")
        if isinstance(v, float):
            _scalar(v, f"{path}: set.{k}")
        if k in keys:
            raise ConfigError(f"{path}: {k} is both in [set] and a swept parameter.")

    base_doc = load_toml(base)
    files = absolute_paths(base_doc, base.parent)
    for k, v in fixed.items():
        set_dotted(base_doc, k, v, f"{path}: set")

    # the points: grid x Latin-hypercube samples x seeds
    grid_params = [p for p in params if p.kind == "values"]
    grid = list(itertools.product(*[p.values for p in grid_params])) or [()]
    if lhs:
        from scipy.stats import qmc

        u = qmc.LatinHypercube(d=len(lhs), seed=sample.seed).random(sample.n)
        lhs_rows = [tuple(float(p.low + (p.high - p.low) * u[i, j]) for j, p in enumerate(lhs))
                    for i in range(sample.n)]
    else:
        lhs_rows = [()]
    seed_rows = [(s,) for s in seeds] or [()]
    points = []
    for g, l, s in itertools.product(grid, lhs_rows, seed_rows):
        values = dict(zip([p.key for p in grid_params], g)) | dict(zip([p.key for p in lhs], l))
        if s:
            values["track.irregularities.seed"] = s[0]
        pdoc = copy.deepcopy(base_doc)
        where = f"{path}: point {len(points)} ({', '.join(f'{k} = {v!r}' for k, v in values.items())})"
        if s and not isinstance(pdoc.get("track", {}).get("irregularities"), dict):
            raise ConfigError(f"{path}: [irregularities] seeds need a [track.irregularities] table in the base "
                              f"scenario {base} (or in [set]).")
        for k, v in values.items():
            set_dotted(pdoc, k, v, where)
        track_modes = [a for a in analyses if a in TRACK_ANALYSES]
        if track_modes:
            pdoc.setdefault("run", {})["modes"] = track_modes
        h = point_hash(pdoc, files, analyses)
        if "coupled" in analyses:
            # its own zenoh key prefix (the port: a free one, picked by the point's coupled run itself)
            z = pdoc.setdefault("cosim", {}).setdefault("zenoh", {})
            if isinstance(z, dict):
                z.setdefault("key_prefix", f"railcosim-sweep-{h[:12]}")
        if validate:
            validate_point(pdoc, analyses, where)
        points.append(SweepPoint(len(points), values, pdoc, h))
    ids = [p.id for p in points]
    if len(set(ids)) != len(ids):
        raise ConfigError(f"{path}: two points have the same scenario (a parameter does not change it).")
    return Sweep(path, doc.get("name", path.stem), doc.get("description", ""), base, analyses, tuple(quantities),
                 params, tuple(seeds), settings, tuple(points))
