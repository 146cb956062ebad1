"""Fig. 2b of the paper: the fixed elevation angle φ* against the altitude H (Sec. IV).

For each weighting factor α and altitude H, φ* = arctan(H / x*) with x* the optimal relative
position of (SP1) (Proposition 1, :func:`uavisac.design.sp1.optimal_state`). The paper's
observations are visible: φ* = arctan sqrt(2) = 54.7356° for every H when α = 0; for α = 1,
φ* = 90° up to H~ = sqrt(5) c a_2 / (2 a_1) ≈ 40.25 m and a sharp drop right after it; in
between, φ* first rises and then falls with H.

Files written to ``out_dir``: ``fig2b.png``, ``fig2b.pdf`` and ``fig2b.csv`` with columns

* ``altitude_m`` – H, m;
* ``phi_star_deg_alpha_<α>`` – φ*, degrees, one column per α (e.g. ``phi_star_deg_alpha_0.25``);
* ``x_star_m_alpha_<α>`` – x*, m, one column per α.

(SP1) relaxes the QoS constraint, so ``rate_threshold_bps_hz`` is 0 unless given.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from uavisac.design.sp1 import critical_altitude_m, optimal_state
from uavisac.experiments.output import new_figure, save_figure, write_csv
from uavisac.params import SystemParams

ALPHAS = (0.0, 0.25, 0.5, 0.75, 1.0)


def compute(altitudes_m: np.ndarray, alphas: Sequence[float], params: SystemParams
            ) -> dict[float, tuple[np.ndarray, np.ndarray]]:
    """φ* (deg) and x* (m) on the altitude grid for each α: {α: (phi_deg, x_m)}."""
    out = {}
    for a in alphas:
        phi = np.empty(len(altitudes_m))
        xs = np.empty(len(altitudes_m))
        for i, h in enumerate(altitudes_m):
            s = optimal_state(params.replace(altitude_m=float(h)), a)
            phi[i], xs[i] = s.phi_star_deg, s.x_star_m
        out[float(a)] = (phi, xs)
    return out


def make_figure(out_dir: Path, *, h_min_m: float = 10.0, h_max_m: float = 200.0,
                n_points: int = 400, alphas: Sequence[float] = ALPHAS,
                params: Mapping[str, float] | None = None, **_ignored) -> list[Path]:
    """Make Fig. 2b (φ* against H) with its data.

    Parameters
    ----------
    out_dir : Path
        Output directory (created if needed).
    h_min_m, h_max_m : float
        Altitude range, m (default 10 to 200 m).
    n_points : int
        Number of altitudes (default 400; H~ is added to the grid).
    alphas : sequence of float
        Weighting factors (default 0, 0.25, 0.5, 0.75, 1).
    params : mapping, optional
        Parameter overrides (``SystemParams`` names) on top of the paper's defaults.

    Returns
    -------
    list of Path
        PNG, PDF and CSV written.
    """
    values = {"rate_threshold_bps_hz": 0.0, **dict(params or {})}
    base = SystemParams.from_mapping(values)
    h_tilde = critical_altitude_m(base)
    hs = np.linspace(h_min_m, h_max_m, n_points)
    if h_min_m < h_tilde < h_max_m:
        hs = np.unique(np.append(hs, h_tilde))
    data = compute(hs, alphas, base)

    out_dir = Path(out_dir)
    cols: dict[str, np.ndarray] = {"altitude_m": hs}
    for a, (phi, _) in data.items():
        cols[f"phi_star_deg_alpha_{a:g}"] = phi
    for a, (_, xs) in data.items():
        cols[f"x_star_m_alpha_{a:g}"] = xs
    paths = [write_csv(out_dir / "fig2b.csv", cols)]

    fig, ax = new_figure(figsize=(6.4, 4.4))
    import matplotlib.pyplot as plt

    colors = plt.cm.viridis(np.linspace(0.0, 0.9, len(data)))
    for (a, (phi, _)), col in zip(data.items(), colors, strict=True):
        ax.plot(hs, phi, color=col, lw=1.8, label=f"α = {a:g}")
    phi0 = np.degrees(np.arctan(np.sqrt(2.0)))
    ax.axhline(phi0, color="0.6", lw=0.8, ls=":")
    ax.text(h_max_m, phi0 - 0.6, "arctan√2 = 54.74°", ha="right", va="top", fontsize=8,
            color="0.35")
    if h_min_m < h_tilde < h_max_m:
        ax.axvline(h_tilde, color="k", lw=1.0, ls="--")
        ax.annotate(f"H̃ = √5·c·a₂ / (2a₁) ≈ {h_tilde:.2f} m", xy=(h_tilde, 88.0),
                    xytext=(h_tilde + 12.0, 86.0), fontsize=9, va="top",
                    arrowprops=dict(arrowstyle="->", lw=0.8))
    ax.set_xlabel("UAV altitude H (m)")
    ax.set_ylabel("fixed elevation angle φ* (deg)")
    ax.set_title("Fig. 2b: optimal elevation angle of (SP1)")
    ax.set_xlim(h_min_m, h_max_m)
    ax.set_ylim(min(50.0, np.nanmin([p.min() for p, _ in data.values()]) - 2), 92.0)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="center right", fontsize=9)
    paths = save_figure(fig, out_dir, "fig2b") + paths
    plt.close(fig)
    return paths
