"""``uavisac steady-state``: the steady-state bound of a held relative position (issue 9)."""

from __future__ import annotations

import typer

from uavisac.cli.core import ALPHA_OPTION, ALTITUDE_OPTION, PARAM_OPTION, _sp1_params, echo_json
from uavisac.cli.main import app

#: Keys of ``steady-state --json``, in this order (further keys follow them).
JSON_KEYS = ("x_ss_m", "phi_ss_deg", "pcrb_pos_m2", "pcrb_vel_m2ps2", "pcrb_weighted")


@app.command("steady-state")
def steady_state_command(
    altitude: float | None = ALTITUDE_OPTION,
    alpha: float | None = ALPHA_OPTION,
    param: list[str] | None = PARAM_OPTION,
    geometry: str = typer.Option(
        "line", "--geometry",
        help="line (held x) or plane (held ring |r| = rho; uses a4)."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
) -> None:
    """Best held relative position x_ss and its steady-state PCRB (fixed point of the PCRB
    recursion at v = 0), minimised over 0 <= x <= x_c (plane: over ring radii rho).

    rate_threshold_bps_hz defaults to 0 here (no QoS radius) unless given with --param.
    """
    from uavisac.bounds.steady_state import steady_state
    from uavisac.simulation.geometry import get_geometry

    params = _sp1_params(param, altitude, alpha, geometry)
    model = get_geometry(geometry).stationary
    if model is None:
        from uavisac.params import ParameterError
        from uavisac.simulation.geometry import GEOMETRIES

        allowed = [g.name for g in GEOMETRIES.values() if g.stationary is not None]
        raise ParameterError(f"--geometry {geometry!r} has no steady-state bound; allowed: "
                             f"{', '.join(allowed)}")
    s = steady_state(params, geometry=model)
    if as_json:
        echo_json(s.to_dict(), JSON_KEYS)
        return
    typer.echo(f"steady-state bound of a held {model.held} ({s.geometry}), "
               f"H = {params.altitude_m:g} m, alpha = {s.alpha:g}")
    typer.echo(f"  x_ss   = {s.x_ss_m:.6f} m")
    typer.echo(f"  phi_ss = {s.phi_ss_deg:.6f} deg")
    typer.echo(f"  PCRB_x = {s.pcrb_pos_m2:.6e} m^2")
    typer.echo(f"  PCRB_v = {s.pcrb_vel_m2ps2:.6e} m^2/s^2")
    typer.echo(f"  weighted = {s.pcrb_weighted:.6e}")
    typer.echo(f"  converged = {s.converged} ({s.message})")
