"""Sweep specifications: a TOML file, validated completely before any work starts.

A spec names the Monte Carlo settings and a grid whose Cartesian product is the sweep::

    trials = 6000            # Monte Carlo trials per grid point (>= 1), required
    slots = 600              # horizon N (default: the scenario's, 100)
    seed = 7                 # run seed (>= 0, default: the scenario file's, else 0)
    scenario = "scen.toml"   # optional scenario file (relative to this file); its [params]
                             # are the base parameters, its policy / alpha the defaults of
                             # axes that are not in the grid
    geometry = "plane"       # optional: "line" (default: the scenario's) or "plane"
    [grid]                   # axis name -> non-empty list of distinct values
    altitude_m = [30, 50, 80]        # any SystemParams name (`uavisac params`)
    alpha = [0.2, 0.8]               # the weight α in [0, 1]
    policy = ["proposed", "right-above", "my_policy.py:mine"]  # names, PATH.py:NAME (relative
                                     # to this file) or MODULE:NAME (`uavisac policies`)
    geometry = ["line", "plane"]     # the geometry (the scenario's keys of that geometry)
    n_objects = [1, 2, 4]            # objects geometry only: M objects of the layout
    layout = ["default", "crossing"]  # objects geometry only: simulation.objects_loop.LAYOUTS
    objective = ["sum", "max"]       # objects geometry only: the design's objective

The objects axes (``n_objects``, ``layout``, ``objective``) need every point's geometry to
be ``"objects"``. A point with ``n_objects`` or ``layout`` gets the objects of
``simulation.objects_loop.layout(layout, n_objects)`` (layout ``"default"`` when it is not
an axis; when n_objects is not an axis, the layout's own number of objects for the layouts
of a fixed size, else the scenario's number of objects); ``objective`` replaces the
scenario's. The store of a sweep with the objects geometry holds the served
object's statistics (``served_object``, 0 by default) under the usual names and the
objective's aggregate ``objective_pred`` / ``objective_actual`` (see
:data:`OBJECTS_STATS`).

The axes keep the order of the file: the first axis varies slowest (C order), point ``i`` of
the sweep is ``numpy.unravel_index(i, shape)``. A grid has at most :data:`MAX_POINTS` points.

Every grid point uses the same seed (common random numbers): trial ``t`` of every point
draws the same normals, so differences between policies or parameter values are not blurred
by independent sampling noise. Statistics of different points are therefore correlated.

:func:`load_spec` refuses an unknown name, an empty or non-list axis, a repeated value, a
value of the wrong type, an unknown policy and any grid point whose :class:`SystemParams`
is invalid, with a one-line :class:`~uavisac.params.ParameterError`.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from uavisac.io import read_toml
from uavisac.params import (
    PARAM_SPECS,
    PLANE_ONLY_PARAMS,
    ParameterError,
    SystemParams,
    check_geometry_params,
    check_names,
)
from uavisac.simulation.scenario import Scenario, load_scenario_file

#: Version of the canonical spec layout stored in a sweep store.
SPEC_FORMAT = 1
#: Keys allowed at the top level of a spec file.
TOP_KEYS = ("trials", "slots", "seed", "scenario", "geometry", "grid")
#: Largest grid: the store has one chunk file per point and variable, and creating,
#: validating and resuming a grid cost time and memory proportional to its points
#: (10^5 points: ~2.6 million files, about a minute to create and validate).
MAX_POINTS = 100_000
#: Grid axis names besides the SystemParams names (string-valued axes).
EXTRA_AXES = ("policy", "geometry")
#: Grid axes of the objects geometry only (issue 18): number of objects, layout, objective.
OBJECTS_AXES = ("n_objects", "layout", "objective")
#: Statistics a sweep with the objects geometry stores besides the engine's STATS_UNITS
#: (those of the served object): the objective's aggregate per slot (trial mean of Σ_k w_k
#: f_k or max_k w_k f_k of the weighted predicted / actual PCRBs; ``objects_stats``).
OBJECTS_STATS = {"objective_pred": "mixed", "objective_actual": "mixed"}


def axis_names() -> tuple[str, ...]:
    """Names a grid axis may have: every SystemParams name (including ``alpha``), ``policy``,
    ``geometry``."""
    return SystemParams.names() + EXTRA_AXES + OBJECTS_AXES


@dataclasses.dataclass(frozen=True)
class GridPoint:
    """One point of a sweep: flat index, index per axis and everything its run needs."""

    index: int
    indices: tuple[int, ...]
    values: dict[str, Any]
    params: SystemParams
    policy: str
    alpha: float
    scenario: Scenario

    def label(self) -> str:
        """``name=value`` pairs of the point, e.g. ``altitude_m=30, policy=proposed``."""
        return ", ".join(f"{k}={_fmt(v)}" for k, v in self.values.items())


@dataclasses.dataclass(frozen=True)
class SweepSpec:
    """A validated sweep: Monte Carlo settings, base inputs and the grid.

    Attributes
    ----------
    trials, slots, seed : int
        Monte Carlo settings shared by all points.
    scenario : Scenario
        Initial truth, prior and horizon (``slots`` already applied).
    base_params : SystemParams
        Parameters of axes not in the grid (paper defaults < scenario file's [params]).
    policy, alpha : str, float
        Policy and α of points when they are not grid axes.
    grid : tuple of (name, tuple of values)
        The axes in file order with normalised values (float or int per parameter, str for
        policy).
    """

    trials: int
    slots: int
    seed: int
    scenario: Scenario
    base_params: SystemParams
    policy: str
    alpha: float
    grid: tuple[tuple[str, tuple[Any, ...]], ...]
    #: Directory that relative ``PATH.py:NAME`` policies are relative to (the spec file's).
    base_dir: str | None = None

    @property
    def axes(self) -> tuple[str, ...]:
        return tuple(name for name, _ in self.grid)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(values) for _, values in self.grid)

    @property
    def n_points(self) -> int:
        return math.prod(self.shape)

    @property
    def has_objects(self) -> bool:
        """True if some point has the objects geometry (the store then also holds
        :data:`OBJECTS_STATS`)."""
        return "objects" in dict(self.grid).get("geometry", (self.scenario.geometry,))

    @property
    def coords(self) -> dict[str, tuple[Any, ...]]:
        return dict(self.grid)

    def point(self, index: int) -> GridPoint:
        """Grid point number ``index`` (C order over the axes)."""
        idx = tuple(int(i) for i in np.unravel_index(index, self.shape))
        values = {name: vals[i] for (name, vals), i in zip(self.grid, idx, strict=True)}
        changes = {k: v for k, v in values.items()
                   if k not in EXTRA_AXES + OBJECTS_AXES}
        params = self.base_params.replace(**changes) if changes else self.base_params
        from uavisac.design.registry import policy_ref

        policy = policy_ref(values.get("policy", self.policy), self.base_dir)
        alpha = float(values["alpha"]) if "alpha" in values else self.alpha
        scenario = self.scenario
        if "geometry" in values and values["geometry"] != scenario.geometry:
            scenario = scenario.replace(geometry=values["geometry"])
        scenario = _objects_scenario(scenario, values)
        return GridPoint(index, idx, values, params, policy, alpha, scenario)

    def points(self) -> Iterator[GridPoint]:
        for i in range(self.n_points):
            yield self.point(i)

    def canonical(self) -> dict[str, Any]:
        """The resolved spec as plain JSON data (what a store records and compares)."""
        return {
            "format": SPEC_FORMAT,
            "trials": self.trials,
            "slots": self.slots,
            "seed": self.seed,
            "scenario": dataclasses.asdict(self.scenario),
            "base_params": self.base_params.to_dict(),
            "policy": self.policy,
            "alpha": self.alpha,
            "grid": [[name, list(values)] for name, values in self.grid],
            **self._policy_sources(),
        }

    def _policy_sources(self) -> dict[str, Any]:
        """Hashes of the sources of the policies from outside the package (a store made
        with another version of such a policy is not resumed); {} when there are none."""
        from uavisac.design.registry import get_policy, policy_ref

        labels = dict(self.grid).get("policy", (self.policy,))
        geometry = dict(self.grid).get("geometry", (self.scenario.geometry,))[0]
        out = {}
        for label in labels:
            if ":" in label:
                spec = get_policy(policy_ref(label, self.base_dir), geometry)
                out[label] = spec.source_sha256
        return {"policy_sources": out} if out else {}

    def canonical_json(self) -> str:
        """:meth:`canonical` as compact JSON with a fixed key order (byte-comparable)."""
        return json.dumps(self.canonical(), sort_keys=True, separators=(",", ":"))


def _objects_scenario(scenario: Scenario, values: Mapping[str, Any]) -> Scenario:
    """The scenario of a point with objects axes (module docstring); ``scenario`` if none."""
    changes: dict[str, Any] = {}
    if "n_objects" in values or "layout" in values:
        from uavisac.simulation.objects_loop import LAYOUTS, layout

        name = values.get("layout", "default")
        fixed = getattr(LAYOUTS.get(name), "n_objects", None)  # a layout of fixed size
        n = values.get("n_objects", fixed or len(scenario.objects) or 1)
        changes["objects"] = layout(name, n)
        changes["served_object"] = scenario.served_object
    if "objective" in values:
        changes["objective"] = values["objective"]
    return scenario.replace(**changes) if changes else scenario


def _fmt(v: Any) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def _check_int(name: str, value: Any, lo: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < lo:
        raise ParameterError(f"spec {name}={value!r} is not allowed; allowed: an integer >= {lo}")
    return value


def _normalise_axis(name: str, values: Any) -> tuple[Any, ...]:
    if not isinstance(values, list):
        raise ParameterError(f"grid.{name} must be a list of values, got {values!r}")
    if not values:
        raise ParameterError(f"grid.{name} is an empty list; give at least one value")
    out: list[Any] = []
    for v in values:
        if name == "policy":  # checked per geometry by _validate_geometries
            if not isinstance(v, str) or not v:
                raise ParameterError(f"grid.policy value {v!r} is not a policy name, "
                                     "PATH.py:NAME or MODULE:NAME")
            out.append(v)
            continue
        if name == "geometry":
            from uavisac.simulation.geometry import GEOMETRIES

            if v not in GEOMETRIES:
                raise ParameterError(
                    f"grid.geometry value {v!r} is not allowed; allowed: "
                    f"{', '.join(GEOMETRIES)}")
            out.append(v)
            continue
        if name in ("layout", "objective"):
            from uavisac.design.objects import OBJECTIVES
            from uavisac.simulation.objects_loop import LAYOUTS

            allowed = LAYOUTS if name == "layout" else OBJECTIVES
            if v not in allowed:
                raise ParameterError(f"grid.{name} value {v!r} is not allowed; allowed: "
                                     f"{', '.join(allowed)}")
            out.append(v)
            continue
        if name == "n_objects":
            from uavisac.design.objects import MAX_OBJECTS

            if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= MAX_OBJECTS:
                raise ParameterError(f"grid.n_objects value {v!r} out of range; allowed: "
                                     f"an integer 1..{MAX_OBJECTS}")
            out.append(v)
            continue
        kind = PARAM_SPECS[name].kind
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise ParameterError(f"grid.{name} value {v!r} is not a finite number")
        if kind is int:
            if float(v) != int(v):
                raise ParameterError(f"grid.{name} value {v!r} is not an integer")
            out.append(int(v))
        else:
            out.append(float(v))
    seen = set()
    for v in out:
        if v in seen:
            raise ParameterError(f"grid.{name} repeats the value {_fmt(v)}")
        seen.add(v)
    return tuple(out)


def parse_spec(data: Mapping[str, Any], base_dir: Path | None = None,
               geometry_option: str = "spec geometry") -> SweepSpec:
    """Validate spec data (the parsed TOML) into a :class:`SweepSpec`.

    ``geometry_option`` names the source of ``data["geometry"]`` in messages (``--geometry``
    when it came from the command line). A top-level geometry that contradicts a
    ``geometry`` grid axis is refused.

    Raises
    ------
    ParameterError
        For any unknown name or invalid value, and for any invalid grid point.
    FileNotFoundError
        For a missing scenario file.
    """
    data = dict(data)
    check_names(data, TOP_KEYS, "spec key",
                f"known: {', '.join(TOP_KEYS)}; grid axes go in the [grid] table")
    if "trials" not in data:
        raise ParameterError("spec lacks `trials` (Monte Carlo trials per grid point)")
    trials = _check_int("trials", data["trials"], 1)

    scenario = Scenario()
    file_params: dict[str, Any] = {}
    run: dict[str, Any] = {}
    if "scenario" in data:
        if not isinstance(data["scenario"], str):
            raise ParameterError(f"spec scenario={data['scenario']!r} must be a file name")
        path = Path(data["scenario"])
        if not path.is_absolute() and base_dir is not None:
            path = Path(base_dir) / path
        sf = load_scenario_file(path)
        scenario, file_params, run = sf.scenario, sf.params, sf.run
    grid_geos = data.get("grid", {}).get("geometry") if isinstance(data.get("grid"),
                                                                     dict) else None
    if "geometry" in data:
        if isinstance(grid_geos, list) and any(g != data["geometry"] for g in grid_geos):
            shown = ", ".join(map(str, grid_geos))
            raise ParameterError(
                f"{geometry_option} {data['geometry']!r} contradicts the grid's geometry "
                f"axis [{shown}]; give the geometry once (in the grid or "
                f"{'with --geometry' if geometry_option == '--geometry' else 'at the top level'})")
        scenario = scenario.replace(geometry=data["geometry"])
    slots = _check_int("slots", data.get("slots", scenario.slots), 1)
    scenario = scenario.replace(slots=slots)
    seed = _check_int("seed", data.get("seed", run.get("seed", 0)), 0)
    from uavisac.simulation.random import run_key

    try:
        run_key(seed)
    except ValueError as exc:
        raise ParameterError(f"spec seed={seed!r}: {exc}") from None

    base = SystemParams.from_mapping(file_params)
    policy = run.get("policy", "proposed")
    if not isinstance(policy, str) or not policy:
        raise ParameterError(f"scenario policy={policy!r} is not allowed; allowed: a policy "
                             "name, PATH.py:NAME or MODULE:NAME")
    alpha = run.get("alpha", base.alpha)
    base = base.replace(alpha=alpha)  # validates α
    alpha = base.alpha

    grid = data.get("grid")
    if not isinstance(grid, dict) or not grid:
        raise ParameterError("spec needs a non-empty [grid] table (axis name = list of values)")
    check_names(grid, axis_names(), "grid axis",
                "allowed: a SystemParams name — see `uavisac params` — policy, geometry, "
                "n_objects, layout or objective")
    axes = tuple((name, _normalise_axis(name, values)) for name, values in grid.items())
    spec = SweepSpec(trials, slots, seed, scenario, base, policy, alpha, axes,
                     None if base_dir is None else str(Path(base_dir).resolve()))
    if spec.n_points > MAX_POINTS:
        shape = " x ".join(str(n) for n in spec.shape)
        raise ParameterError(
            f"the grid has {spec.n_points:,} points ({shape}); a store holds at most "
            f"{MAX_POINTS:,} (one file per point and statistic: {spec.n_points * 26:,} "
            "files); split the sweep into several specs")
    _validate_points(spec)
    _validate_geometries(spec)
    _validate_objects(spec)
    return spec


def _validate_objects(spec: SweepSpec) -> None:
    """Objects axes only with the objects geometry; every combination of them builds."""
    obj_axes = [(name, values) for name, values in spec.grid if name in OBJECTS_AXES]
    if not obj_axes:
        return
    geos = dict(spec.grid).get("geometry", (spec.scenario.geometry,))
    other = [g for g in geos if g != "objects"]
    if other:
        name, values = obj_axes[0]
        where = "grid point" if "geometry" in spec.axes else "spec"
        raise ParameterError(
            f"grid.{name} = [{', '.join(map(_fmt, values))}] is not allowed with the "
            f"{where} geometry={other[0]!r}; allowed: geometry = \"objects\" (the objects "
            "axes apply to the objects geometry only)")
    scen = spec.scenario if spec.scenario.geometry == "objects" else spec.scenario.replace(
        geometry="objects")
    names = [name for name, _ in obj_axes]
    for combo in itertools.product(*(values for _, values in obj_axes)):
        values = dict(zip(names, combo, strict=True))
        try:
            _objects_scenario(scen, values)  # validates the objects and served_object
        except ParameterError as exc:
            where = ", ".join(f"{k}={_fmt(v)}" for k, v in values.items())
            raise ParameterError(f"grid point {where}: {exc}") from None


def _validate_geometries(spec: SweepSpec) -> None:
    """Every (geometry, policy) pair of the grid runs, and every point's path loads."""
    from uavisac.design.registry import get_policy, policy_ref

    geos = dict(spec.grid).get("geometry", (spec.scenario.geometry,))
    pols = dict(spec.grid).get("policy", (spec.policy,))
    if "line" in geos:  # plane-only parameters would be silently ignored on the line
        where = "grid point geometry=line: " if len(geos) > 1 else ""
        check_geometry_params(spec.base_params, "line", where)
        for name, values in spec.grid:
            for v in values if name in PLANE_ONLY_PARAMS else ():
                check_geometry_params({name: v}, "line",
                                      f"grid point geometry=line, {name}={_fmt(v)}: ")
    for g in geos:
        scen = spec.scenario if g == spec.scenario.geometry else spec.scenario.replace(
            geometry=g)
        for pol in pols:
            try:
                get_policy(policy_ref(pol, spec.base_dir), g)
            except ParameterError as exc:
                raise ParameterError(f"grid point geometry={g}, policy={pol}: {exc}"
                                     ) from None
        scen.path(spec.base_params)


def _validate_points(spec: SweepSpec) -> None:
    """Build the SystemParams of every distinct parameter combination of the grid."""
    param_axes = [(name, values) for name, values in spec.grid
                  if name not in EXTRA_AXES + OBJECTS_AXES]
    names = [name for name, _ in param_axes]
    for combo in itertools.product(*(values for _, values in param_axes)):
        changes = dict(zip(names, combo, strict=True))
        try:
            spec.base_params.replace(**changes)
        except ParameterError as exc:
            where = ", ".join(f"{k}={_fmt(v)}" for k, v in changes.items())
            raise ParameterError(f"grid point {where}: {exc}") from None


def load_spec(path: Path, geometry: str | None = None) -> SweepSpec:
    """Read and validate a sweep spec TOML file (see the module docstring); ``geometry``
    (``--geometry``) overrides its ``geometry`` key."""
    path = Path(path)
    data = read_toml(path, "sweep spec")
    option = "spec geometry"
    if geometry is not None:  # overrides the spec's geometry key (one level up)
        data["geometry"] = geometry
        option = "--geometry"
    return parse_spec(data, base_dir=path.parent, geometry_option=option)


__all__ = ["OBJECTS_AXES", "OBJECTS_STATS", "GridPoint", "SweepSpec", "axis_names", "load_spec",
           "parse_spec"]
