"""``uavisac optimal-state`` (SP1, paper Sec. III-B) and ``uavisac params`` (Sec. IV table)."""

from __future__ import annotations

import json
import math

import typer

from uavisac.cli.main import app
from uavisac.params import PARAM_SPECS, SystemParams, check_geometry_params

#: Keys of ``optimal-state --json``, in this order (further keys follow them).
JSON_KEYS = ("x_star_m", "v_star_mps", "phi_star_deg", "crb_pos_m2", "crb_vel_m2ps2",
             "rate_bps_hz")


def _sp1_params(param: list[str] | None, altitude: float | None, alpha: float | None,
                geometry: str = "line") -> SystemParams:
    """Parameters for (SP1): ``--param`` items, ``--altitude`` and ``--alpha`` (one level of
    :func:`uavisac.params.merge_sources`: a name given twice with different values is
    refused).

    (SP1) relaxes the QoS constraint (opt-cstrt-a), so unless ``rate_threshold_bps_hz`` is
    given explicitly it is set to 0 (any altitude is then valid). A plane-only parameter
    other than its default is refused in the line geometry.
    """
    from uavisac.cli.common import command_line_params

    values = command_line_params(param, alpha=alpha, altitude_m=altitude)
    values.setdefault("rate_threshold_bps_hz", 0.0)
    params = SystemParams.from_mapping(values)
    check_geometry_params(params, geometry)
    return params


def _json_number(v):
    # strict JSON has no Infinity/NaN: a bound that is +inf (x* = 0) is written as null
    return v if not isinstance(v, float) or math.isfinite(v) else None


def echo_json(d: dict, keys: tuple[str, ...]) -> None:
    """Print ``d`` as one strict JSON object, ``keys`` first (non-finite numbers → null)."""
    out = {k: _json_number(d[k]) for k in keys}
    out.update({k: _json_number(v) for k, v in d.items() if k not in out})
    typer.echo(json.dumps(out, allow_nan=False))


#: Options shared by the commands that evaluate one design point (optimal-state,
#: steady-state).
ALTITUDE_OPTION = typer.Option(None, "--altitude", help="UAV altitude H, m (= --param "
                               "altitude_m=...).")
ALPHA_OPTION = typer.Option(None, "--alpha", help="Weighting factor α in [0, 1] (= "
                            "--param alpha=...).")
PARAM_OPTION = typer.Option(None, "--param", help="NAME=VALUE, repeatable (see `uavisac "
                            "params`).")


@app.command("optimal-state")
def optimal_state_command(
    altitude: float | None = ALTITUDE_OPTION,
    alpha: float | None = ALPHA_OPTION,
    param: list[str] | None = PARAM_OPTION,
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object (a bound that "
                                 "is +inf is written as null)."),
) -> None:
    """Optimal relative motion state x* = [x*, 0] of (SP1) (Prop. 1) and its bounds and rate.

    (SP1) relaxes the QoS and speed constraints; rate_threshold_bps_hz defaults to 0 here.
    """
    from uavisac.design.sp1 import optimal_state

    params = _sp1_params(param, altitude, alpha)
    s = optimal_state(params)
    if as_json:
        echo_json(s.to_dict(), JSON_KEYS)
        return
    typer.echo(f"optimal relative motion state of (SP1), H = {params.altitude_m:g} m, "
               f"alpha = {s.alpha:g}")
    typer.echo(f"  x*     = {s.x_star_m:.6f} m   (bracket [x_l, x_u] = "
               f"[{s.x_lower_m:.6g}, {s.x_upper_m:.6g}] m)")
    typer.echo(f"  v*     = {s.v_star_mps:.6g} m/s")
    typer.echo(f"  phi*   = {s.phi_star_deg:.6f} deg")
    typer.echo(f"  CRB_x  = {s.crb_pos_m2:.6e} m^2")
    typer.echo(f"  CRB_v  = {s.crb_vel_m2ps2:.6e} m^2/s^2")
    typer.echo(f"  rate   = {s.rate_bps_hz:.6f} bps/Hz")
    typer.echo(f"  method = {s.method} ({s.message})")


@app.command("params")
def params_command() -> None:
    """List every parameter and scenario key: default, unit, allowed range and meaning."""
    import dataclasses

    from uavisac.simulation.scenario import SCENARIO_KEYS, Scenario

    defaults = SystemParams().to_dict()
    rows = [(name, f"{defaults[name]:g}", spec.unit, spec.allowed(), spec.symbol, spec.meaning)
            for name, spec in PARAM_SPECS.items()]
    _table(("name", "default", "unit", "allowed", "symbol", "meaning"), rows)
    typer.echo("")
    typer.echo("scenario keys (a scenario file's top level; on simulate and montecarlo also "
               "--scenario-param NAME=VALUE unless another option is named):")
    scen = {f.name: getattr(Scenario(), f.name) for f in dataclasses.fields(Scenario)}
    rows = [(name, _text(scen[name]), k.unit or "-", k.allowed, k.geometry, k.option,
             k.meaning) for name, k in SCENARIO_KEYS.items()]
    _table(("name", "default", "unit", "allowed", "geometry", "set with", "meaning"), rows)


def _text(v) -> str:
    return "none" if v is None else f"{v:g}" if isinstance(v, int | float) else str(v)


def _table(head: tuple[str, ...], rows: list[tuple[str, ...]]) -> None:
    """Columns padded to their widest cell; the last column (the meaning) is not padded."""
    n = len(head) - 1
    widths = [max(len(r[i]) for r in [*rows, head]) for i in range(n)]
    for r in [head, *rows]:
        typer.echo("  ".join(c.ljust(w) for c, w in zip(r[:n], widths, strict=True))
                   + "  " + r[n])
