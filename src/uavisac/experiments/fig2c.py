"""Fig. 2c of the paper: the sensing–communication (S&C) performance bounds (Sec. IV).

With a_1 = 0.15, the sensing performance 1/g(x, 0) (g of (SP1), eq. ``opt-sp``) and the
communication performance R(x) (achievable rate, Sec. II-B-3) are traced parametrically over
the relative position x from 0 (UAV right above the object: largest rate) to a large value,
one curve per weighting factor α. The optimum x* of (SP1) (Proposition 1) is marked on each
curve. For α < 1 the sensing performance is 0 at x = 0 (CRB_v = +inf, the Doppler carries no
velocity information), i.e. where the rate is largest; for α = 1 and ξ(H) <= 0 the sensing
optimum coincides with the largest rate.

Files written to ``out_dir``: ``fig2c.png``, ``fig2c.pdf``, and

* ``fig2c.csv`` with columns ``x_m`` (relative position, m), ``rate_bps_hz`` (R(x), bps/Hz)
  and ``inv_g_alpha_<α>`` (1/g(x, 0), in 1/(α m² + (1-α) m²/s²)) per α;
* ``fig2c_optima.csv`` with columns ``alpha``, ``x_star_m``, ``rate_bps_hz``, ``inv_g``
  (the marked optima).

(SP1) relaxes the QoS constraint, so ``rate_threshold_bps_hz`` is 0 unless given.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from uavisac.design.sp1 import objective, optimal_state
from uavisac.experiments.output import new_figure, save_figure, write_csv
from uavisac.model import rate_bps_hz
from uavisac.params import SystemParams

ALPHAS = (0.0, 0.25, 0.5, 0.75, 1.0)


def make_figure(out_dir: Path, *, a1: float = 0.15, x_max_m: float | None = None,
                n_points: int = 800, alphas: Sequence[float] = ALPHAS,
                params: Mapping[str, float] | None = None, **_ignored) -> list[Path]:
    """Make Fig. 2c (sensing 1/g(x, 0) against rate R(x), parametric in x) with its data.

    Parameters
    ----------
    out_dir : Path
        Output directory (created if needed).
    a1 : float
        Elevation-measurement constant a_1 (the paper uses 0.15 for this figure).
    x_max_m : float, optional
        Largest relative position traced, m (default 4 H).
    n_points : int
        Number of positions (geometric grid from 1e-4 H to x_max, plus x = 0 and the optima).
    alphas : sequence of float
        Weighting factors (default 0, 0.25, 0.5, 0.75, 1).
    params : mapping, optional
        Parameter overrides (``SystemParams`` names) on top of the paper's defaults.

    Returns
    -------
    list of Path
        PNG, PDF and the two CSV files written.
    """
    values = {"rate_threshold_bps_hz": 0.0, "a1": a1, **dict(params or {})}
    p = SystemParams.from_mapping(values)
    h = p.altitude_m
    k = p.constants()
    x_max = 4.0 * h if x_max_m is None else float(x_max_m)
    optima = {float(a): optimal_state(p, a) for a in alphas}
    xs = np.concatenate([[0.0], h * np.geomspace(1e-4, x_max / h, n_points - 1)])
    xs = np.unique(np.concatenate([xs, [s.x_star_m for s in optima.values()]]))
    rate = np.asarray(rate_bps_hz(xs, k))
    cols: dict[str, np.ndarray] = {"x_m": xs, "rate_bps_hz": rate}
    with np.errstate(divide="ignore", invalid="ignore"):
        for a in optima:
            cols[f"inv_g_alpha_{a:g}"] = 1.0 / np.asarray(objective(xs, a, p))
        opt_inv_g = [1.0 / float(objective(s.x_star_m, a, p)) for a, s in optima.items()]

    out_dir = Path(out_dir)
    paths = [write_csv(out_dir / "fig2c.csv", cols),
             write_csv(out_dir / "fig2c_optima.csv", {
                 "alpha": list(optima),
                 "x_star_m": [s.x_star_m for s in optima.values()],
                 "rate_bps_hz": [s.rate_bps_hz for s in optima.values()],
                 "inv_g": opt_inv_g})]

    fig, (ax, zoom) = new_figure(1, 2, figsize=(11.0, 4.4),
                                 gridspec_kw={"width_ratios": [1.25, 1.0]})
    import matplotlib.pyplot as plt

    colors = plt.cm.viridis(np.linspace(0.0, 0.9, len(optima)))
    r_zoom = min(s.rate_bps_hz for s in optima.values()) - 0.25
    for (a, s), col, ig in zip(optima.items(), colors, opt_inv_g, strict=True):
        y = cols[f"inv_g_alpha_{a:g}"]
        ok = y > 0
        for axis in (ax, zoom):
            axis.plot(rate[ok], y[ok], color=col, lw=1.8, label=f"α = {a:g}")
            axis.plot([s.rate_bps_hz], [ig], "o", color=col, ms=7, mec="k", mew=0.8,
                      zorder=5)
    ax.plot([], [], "o", color="w", mec="k", label="optimum x* (Prop. 1)")
    finite = np.concatenate([cols[f"inv_g_alpha_{a:g}"] for a in optima])
    top = finite[np.isfinite(finite) & (finite > 0)].max()
    ax.set_yscale("log")
    ax.set_ylim(top * 1e-5, top * 3.0)
    ax.set_xlim(rate.min(), rate.max() + 0.05)
    ax.set_title("full range (log scale)")
    zoom.set_xlim(r_zoom, rate.max() + 0.03)
    zoom.set_ylim(0.0, top * 1.15)
    zoom.ticklabel_format(axis="y", style="sci", scilimits=(0, 0))
    zoom.set_title("zoom near the optima (linear scale)")
    ax.legend(loc="lower right", fontsize=9)
    from matplotlib.patches import Rectangle

    ax.add_patch(Rectangle((r_zoom, top * 0.25), rate.max() + 0.03 - r_zoom, top * 1.2,
                           fill=False, ec="0.4", lw=0.8, ls="--"))
    for axis in (ax, zoom):
        axis.set_xlabel("communication performance R(x) (bps/Hz)")
        axis.grid(True, which="major", alpha=0.3)
    ax.set_ylabel("sensing performance 1/g(x, 0)\n(1/m², 1/(m/s)² weighted by α, 1 − α)")
    fig.suptitle(f"Fig. 2c: sensing-communication performance bounds, traced over x >= 0 "
                 f"(a₁ = {p.a1:g}, H = {h:g} m)", y=1.02)
    paths = save_figure(fig, out_dir, "fig2c") + paths
    plt.close(fig)
    return paths
