"""Tests of Fig. 2b and Fig. 2c (uavisac.experiments.fig2b / fig2c): files, CSV columns and
the plotted data against independent values."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from uavisac.cli.main import main

C = 3e8
A2 = 1.2e-7
K_RADAR = 10.0 * 1e4 * 1024 * (1e-4 * 100 / (64 * math.pi**3)) / 1e-11  # by hand
SNR_CONST = 10.0 * 32 * 1e-4 / (16 * math.pi**2 * 1e-11)  # P_A N_t λ² / (16 π² σ_C²)
PHI0 = math.degrees(math.atan(math.sqrt(2.0)))  # 54.7356°
ALPHAS = ["0", "0.25", "0.5", "0.75", "1"]


def _read(path: Path) -> tuple[list[str], dict[str, np.ndarray]]:
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    head = rows[0]
    data = np.array(rows[1:], dtype=float)
    return head, {name: data[:, i] for i, name in enumerate(head)}


@pytest.fixture(scope="module")
def fig2b(tmp_path_factory):
    out = tmp_path_factory.mktemp("fig2b")
    main(["figure", "2b", "--out", str(out)])
    return out


@pytest.fixture(scope="module")
def fig2c(tmp_path_factory):
    out = tmp_path_factory.mktemp("fig2c")
    main(["figure", "2c", "--out", str(out)])
    return out


def _check_images(out: Path, stem: str):
    png, pdf = out / f"{stem}.png", out / f"{stem}.pdf"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000
    assert pdf.read_bytes()[:5] == b"%PDF-" and pdf.stat().st_size > 5_000


# ------------------------------------------------------------------------------- Fig. 2b
def test_fig2b_files_and_columns(fig2b):
    _check_images(fig2b, "fig2b")
    head, d = _read(fig2b / "fig2b.csv")
    assert head == (["altitude_m"] + [f"phi_star_deg_alpha_{a}" for a in ALPHAS]
                    + [f"x_star_m_alpha_{a}" for a in ALPHAS])
    h = d["altitude_m"]
    assert h[0] == 10.0 and h[-1] == 200.0 and 395 <= len(h) <= 410
    assert np.all(np.diff(h) > 0)
    for a in ALPHAS:  # φ* = arctan(H / x*)
        np.testing.assert_allclose(d[f"phi_star_deg_alpha_{a}"],
                                   np.degrees(np.arctan2(h, d[f"x_star_m_alpha_{a}"])),
                                   rtol=1e-12)


def test_fig2b_alpha0_constant_at_arctan_sqrt2(fig2b):
    _, d = _read(fig2b / "fig2b.csv")
    np.testing.assert_allclose(d["phi_star_deg_alpha_0"], 54.7356103172, atol=1e-8)
    np.testing.assert_allclose(d["phi_star_deg_alpha_0"], PHI0, rtol=1e-13)


def test_fig2b_alpha1_jump_at_h_tilde(fig2b):
    _, d = _read(fig2b / "fig2b.csv")
    h, phi = d["altitude_m"], d["phi_star_deg_alpha_1"]
    h_tilde = math.sqrt(5) * C * A2 / 2  # a1 = 1
    assert h_tilde == pytest.approx(40.25, abs=0.005)
    assert np.all(phi[h <= h_tilde] == 90.0)
    assert np.all(phi[h > h_tilde * (1 + 1e-9)] < 90.0)
    # sharp change: from 90° to below 75° within 2 m above H~
    assert phi[(h > h_tilde) & (h < h_tilde + 2.0)].min() < 75.0
    # independent values above H~: χ = tan²φ* is the largest root of
    # ξ χ³ - 12 a1² H² χ - 8 a1² H² = 0 (stationarity of CRB_x, solved here with numpy)
    for i in np.flatnonzero(h > h_tilde + 0.5)[::25]:
        xi = 4 * h[i] ** 2 - 5 * (C * A2) ** 2
        roots = np.roots([xi, 0.0, -12 * h[i] ** 2, -8 * h[i] ** 2])
        chi = max(r.real for r in roots if abs(r.imag) < 1e-9)
        assert phi[i] == pytest.approx(math.degrees(math.atan(math.sqrt(chi))), rel=1e-10)


def _g(x, h, alpha, a1=1.0):
    d2 = x * x + h * h
    crbx = 1 / (K_RADAR * h**4 / (a1**2 * d2**5) + 4 * x * x * K_RADAR / (C**2 * A2**2 * d2**3))
    crbv = 600.0**2 * C**2 * d2**3 / (4 * K_RADAR * 9e20 * x * x)
    return alpha * crbx + (1 - alpha) * crbv


def test_fig2b_intermediate_alpha_rise_then_fall_and_brute_force(fig2b):
    _, d = _read(fig2b / "fig2b.csv")
    h = d["altitude_m"]
    prev = d["phi_star_deg_alpha_0"]
    for a in ("0.25", "0.5", "0.75"):
        phi = d[f"phi_star_deg_alpha_{a}"]
        i = int(np.argmax(phi))
        assert 15.0 < h[i] < h_tilde_m() and phi[i] > phi[0] + 2 and phi[i] > phi[-1] + 10
        assert np.all(phi >= prev - 1e-9)  # position-velocity trade-off: φ* grows with α
        prev = phi
        for j in (0, 60, 150, 300):  # brute-force x* on a fine grid
            xs = np.linspace(0.2, 1.0, 80001) * h[j]
            x_bf = xs[np.argmin(_g(xs, h[j], float(a)))]
            assert d[f"x_star_m_alpha_{a}"][j] == pytest.approx(x_bf, abs=2e-5 * h[j])


def h_tilde_m():
    return math.sqrt(5) * C * A2 / 2


# ------------------------------------------------------------------------------- Fig. 2c
def test_fig2c_files_and_columns(fig2c):
    _check_images(fig2c, "fig2c")
    head, d = _read(fig2c / "fig2c.csv")
    assert head == ["x_m", "rate_bps_hz"] + [f"inv_g_alpha_{a}" for a in ALPHAS]
    x = d["x_m"]
    assert x[0] == 0.0 and x[-1] >= 3 * 50.0 and np.all(np.diff(x) > 0) and len(x) > 300
    head_o, o = _read(fig2c / "fig2c_optima.csv")
    assert head_o == ["alpha", "x_star_m", "rate_bps_hz", "inv_g"]
    np.testing.assert_array_equal(o["alpha"], [0.0, 0.25, 0.5, 0.75, 1.0])


def test_fig2c_data_match_independent_values(fig2c):
    _, d = _read(fig2c / "fig2c.csv")
    x, h, a1 = d["x_m"], 50.0, 0.15
    np.testing.assert_allclose(d["rate_bps_hz"], np.log2(1 + SNR_CONST / (x * x + h * h)),
                               rtol=1e-12)
    pos = x > 0
    for a in ALPHAS:
        col = d[f"inv_g_alpha_{a}"]
        np.testing.assert_allclose(col[pos], 1 / _g(x[pos], h, float(a), a1), rtol=1e-9)
    # x = 0: CRB_v = +inf so 1/g = 0 for α < 1; α = 1: 1/CRB_x(0) = K / (a1² H⁶)
    assert all(d[f"inv_g_alpha_{a}"][0] == 0.0 for a in ALPHAS[:-1])
    assert d["inv_g_alpha_1"][0] == pytest.approx(K_RADAR / (a1**2 * h**6), rel=1e-12)


def test_fig2c_optima_are_the_curve_maxima(fig2c):
    _, d = _read(fig2c / "fig2c.csv")
    _, o = _read(fig2c / "fig2c_optima.csv")
    for i, a in enumerate(ALPHAS):
        col = d[f"inv_g_alpha_{a}"]
        assert o["inv_g"][i] >= col.max() * (1 - 1e-12)
        j = int(np.argmax(col))
        assert o["x_star_m"][i] == pytest.approx(d["x_m"][j], abs=0.5)
    assert o["x_star_m"][0] == pytest.approx(50 / math.sqrt(2), rel=1e-12)
    assert o["x_star_m"][4] == 0.0  # a1 = 0.15: ξ(50) = 0.09·2500 - 6480 < 0
    assert o["rate_bps_hz"][4] == pytest.approx(math.log2(1 + SNR_CONST / 2500), rel=1e-12)
    assert np.all(np.diff(o["rate_bps_hz"]) > 0)  # larger α: closer, higher rate


def test_a_faceted_plot_keeps_its_title_clear_of_the_panels(tmp_path, monkeypatch):
    """The suptitle of a faceted sweep plot does not overlap the facets' titles."""
    import matplotlib.figure
    import numpy as np
    import xarray as xr

    from uavisac.sweep.views import plot_view

    view = xr.DataArray(np.arange(8.0).reshape(2, 2, 2), name="rmse_pos_m",
                        dims=("alpha", "policy", "altitude_m"),
                        coords={"alpha": [0.2, 0.8], "policy": ["proposed", "right-above"],
                                "altitude_m": [30.0, 50.0]}, attrs={"units": "m"})
    seen = {}
    orig = matplotlib.figure.Figure.savefig

    def spy(self, *a, **kw):
        orig(self, *a, **kw)
        r = self.canvas.get_renderer()
        seen["sup"] = self._suptitle.get_window_extent(r)
        seen["titles"] = [ax.title.get_window_extent(r) for ax in self.axes]

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", spy)
    plot_view(view, "altitude_m", "policy", "alpha", tmp_path / "p.png",
              title="Monte Carlo sweep: 64 trials × 5 slots per point, seed 0;\n"
                    "steady state = mean over slots 3..5")  # two lines, as `uavisac plot`
    assert len(seen["titles"]) == 2
    for t in seen["titles"]:
        assert not seen["sup"].overlaps(t), (seen["sup"], t)
