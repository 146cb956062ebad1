"""The best held relative position x_ss of the steady-state bound against SP1's x* (issue 9).

For H from 10 to 300 m and α in {0, 0.25, 0.5, 0.75, 1} (QoS relaxed,
``rate_threshold_bps_hz`` = 0): the elevation φ_ss = arctan(H / x_ss) of the minimiser of the
steady-state bound (:func:`uavisac.bounds.steady_state.steady_state`) beside φ* of (SP1)
(:func:`uavisac.design.sp1.optimal_state`), and the relative loss of holding x* instead of
x_ss, b(x*) / b(x_ss) − 1.

Files written to ``out_dir``: ``figsteady-state.png``, ``.pdf`` and ``.csv`` (columns
``altitude_m`` and, per α, ``phi_ss_deg_alpha_<α>``, ``phi_sp1_deg_alpha_<α>``,
``bound_alpha_<α>``, ``loss_sp1_alpha_<α>``).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

ALPHAS = (0.0, 0.25, 0.5, 0.75, 1.0)
ALTITUDES_M = tuple(float(h) for h in np.linspace(10.0, 300.0, 30))


def compute(altitudes_m: Sequence[float] = ALTITUDES_M, alphas: Sequence[float] = ALPHAS,
            base=None) -> dict[str, np.ndarray]:
    """The plotted columns (see the module docstring)."""
    from uavisac.bounds.steady_state import steady_state, steady_state_weighted
    from uavisac.design.sp1 import optimal_state
    from uavisac.params import SystemParams

    base = base if base is not None else SystemParams(rate_threshold_bps_hz=0.0)
    cols: dict[str, np.ndarray] = {"altitude_m": np.asarray(altitudes_m, dtype=float)}
    for a in alphas:
        phi_ss, phi_sp1, bnd, loss = [], [], [], []
        for h in altitudes_m:
            p = base.replace(altitude_m=float(h))
            s = steady_state(p, float(a))
            o = optimal_state(p, float(a))
            phi_ss.append(s.phi_ss_deg)
            phi_sp1.append(o.phi_star_deg)
            bnd.append(s.pcrb_weighted)
            loss.append(float(steady_state_weighted(o.x_star_m, float(a), p))
                        / s.pcrb_weighted - 1.0)
        cols[f"phi_ss_deg_alpha_{a:g}"] = np.array(phi_ss)
        cols[f"phi_sp1_deg_alpha_{a:g}"] = np.array(phi_sp1)
        cols[f"bound_alpha_{a:g}"] = np.array(bnd)
        cols[f"loss_sp1_alpha_{a:g}"] = np.array(loss)
    return cols


def make_figure(out_dir: Path, *, altitudes_m: Sequence[float] = ALTITUDES_M,
                alphas: Sequence[float] = ALPHAS, **_ignored) -> list[Path]:
    """Plot φ_ss and φ* against H, and the loss of holding x* (PNG, PDF, CSV)."""
    from uavisac.experiments.output import new_figure, save_figure, write_csv

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cols = compute(altitudes_m, alphas)
    hs = cols["altitude_m"]
    fig, (ax1, ax2) = new_figure(1, 2, figsize=(10.0, 4.2))
    for i, a in enumerate(alphas):
        c = f"C{i}"
        ax1.plot(hs, cols[f"phi_ss_deg_alpha_{a:g}"], "-", color=c, label=f"φ_ss, α = {a:g}")
        ax1.plot(hs, cols[f"phi_sp1_deg_alpha_{a:g}"], ":", color=c, lw=2,
                 label=f"SP1 φ*, α = {a:g}")
        ax2.plot(hs, np.maximum(cols[f"loss_sp1_alpha_{a:g}"], 1e-16), "-", color=c,
                 label=f"α = {a:g}")
    ax1.set_xlabel("altitude H [m]")
    ax1.set_ylabel("elevation angle [deg]")
    ax1.set_title("best held position of the steady-state bound vs SP1", fontsize=9)
    ax1.legend(fontsize=6, ncol=2)
    ax1.grid(True, alpha=0.3)
    ax2.set_yscale("log")
    ax2.set_xlabel("altitude H [m]")
    ax2.set_ylabel("b(x*) / b(x_ss) − 1")
    ax2.set_title("loss of holding SP1's x* instead of x_ss", fontsize=9)
    ax2.legend(fontsize=6)
    ax2.grid(True, alpha=0.3, which="both")
    stem = "figsteady-state"
    paths = save_figure(fig, out_dir, stem)
    import matplotlib.pyplot as plt

    plt.close(fig)
    paths.append(write_csv(out_dir / f"{stem}.csv", cols))
    return paths
