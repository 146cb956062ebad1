"""``uavisac optimal-state`` (SP1, paper Sec. III-B) and ``uavisac params`` (Sec. IV table)."""

from __future__ import annotations

import json
import math

import typer

from uavisac.cli.main import app
from uavisac.params import PARAM_SPECS, SystemParams, parse_param_assignments

#: Keys of ``optimal-state --json``, in this order (further keys follow them).
JSON_KEYS = ("x_star_m", "v_star_mps", "phi_star_deg", "crb_pos_m2", "crb_vel_m2ps2",
             "rate_bps_hz")


def _sp1_params(param: list[str] | None, altitude: float | None, alpha: float | None
                ) -> SystemParams:
    """Parameters for (SP1): ``--param`` items, then ``--altitude`` / ``--alpha`` on top.

    (SP1) relaxes the QoS constraint (opt-cstrt-a), so unless ``rate_threshold_bps_hz`` is
    given explicitly it is set to 0 (any altitude is then valid).
    """
    values: dict[str, float] = parse_param_assignments(list(param or []))
    if altitude is not None:
        values["altitude_m"] = altitude
    if alpha is not None:
        values["alpha"] = alpha
    values.setdefault("rate_threshold_bps_hz", 0.0)
    return SystemParams.from_mapping(values)


def _json_number(v):
    # strict JSON has no Infinity/NaN: a bound that is +inf (x* = 0) is written as null
    return v if not isinstance(v, float) or math.isfinite(v) else None


@app.command("optimal-state")
def optimal_state_command(
    altitude: float | None = typer.Option(None, "--altitude", help="UAV altitude H, m "
                                          "(overrides --param altitude_m)."),
    alpha: float | None = typer.Option(None, "--alpha", help="Weighting factor α in [0, 1] "
                                       "(overrides --param alpha)."),
    param: list[str] | None = typer.Option(
        None, "--param", help="NAME=VALUE, repeatable (see `uavisac params`)."),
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
        d = s.to_dict()
        out = {k: _json_number(d[k]) for k in JSON_KEYS}
        out.update({k: _json_number(v) for k, v in d.items() if k not in out})
        typer.echo(json.dumps(out, allow_nan=False))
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
    """List every parameter: default, unit, allowed range, paper symbol and meaning."""
    defaults = SystemParams().to_dict()
    rows = [(name, f"{defaults[name]:g}", spec.unit, spec.allowed(), spec.symbol, spec.meaning)
            for name, spec in PARAM_SPECS.items()]
    head = ("name", "default", "unit", "allowed", "symbol", "meaning")
    widths = [max(len(r[i]) for r in [*rows, head]) for i in range(5)]
    for r in [head, *rows]:
        typer.echo("  ".join(c.ljust(w) for c, w in zip(r[:5], widths, strict=True))
                   + "  " + r[5])
