"""Tests of the plane geometry's steady-state bound (a held ring |r| = ρ, issue 9).

References written here: the 4 × 4 recursion iterated with plain NumPy matrices, scipy's
DARE solver, the Fisher information at other points of the ring (rotation invariance), and a
brute force over a fine grid of ring radii.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.linalg import solve_discrete_are

from uavisac.bounds.plane import plane_fisher_information
from uavisac.bounds.steady_state import (
    plane_steady_state_mse,
    plane_steady_state_weighted,
    steady_state,
)
from uavisac.cli.main import main
from uavisac.params import ParameterError, SystemParams
from uavisac.sym4 import sym4_to_array


def _params(h=50.0, **kw):
    kw.setdefault("rate_threshold_bps_hz", 0.0)
    return SystemParams(altitude_m=h, **kw)


def _motion(p):
    """G, Q_s of [x, y, v_x, v_y] written out entry by entry."""
    dt, q = p.slot_s, p.process_noise
    g = np.array([[1, 0, dt, 0], [0, 1, 0, dt], [0, 0, 1, 0], [0, 0, 0, 1]], dtype=float)
    a, b, c = dt**3 / 3, dt**2 / 2, dt
    qs = q * np.array([[a, 0, b, 0], [0, a, 0, b], [b, 0, c, 0], [0, b, 0, c]])
    return g, qs


def _j(p, x, y):
    return sym4_to_array(plane_fisher_information(x, y, 0.0, 0.0, p.altitude_m, 0.0,
                                                  p.constants()))


def _iterate(j, p, n_max=200_000):
    g, qs = _motion(p)
    m = np.eye(4)
    for _ in range(n_max):
        m_new = np.linalg.inv(np.linalg.inv(g @ m @ g.T + qs) + j)
        if np.allclose(m_new, m, rtol=1e-13, atol=0.0):
            return m_new
        m = m_new
    raise AssertionError("no convergence")


@pytest.mark.parametrize("h, rho", [(50.0, 3.0), (50.0, 30.0), (20.0, 1.8), (200.0, 20.0),
                                    (100.0, 150.0)])
def test_fixed_point_matches_iteration_and_scipy_dare(h, rho):
    p = _params(h)
    m = plane_steady_state_mse(rho, p)[0]
    j = _j(p, rho, 0.0)
    np.testing.assert_allclose(m, _iterate(j, p), rtol=1e-8, atol=1e-14 * np.abs(m).max())
    # scipy: P = G P Gᵀ − G P Cᵀ (I + C P Cᵀ)⁻¹ C P Gᵀ + Q with J = Cᵀ C (eigen-factor of J)
    g, qs = _motion(p)
    w, u = np.linalg.eigh(j)
    c = (u * np.sqrt(np.clip(w, 0.0, None))).T
    pp = solve_discrete_are(g.T, c.T, qs, np.eye(4))
    ms = np.linalg.inv(np.linalg.inv(pp) + j)
    np.testing.assert_allclose(m, ms, rtol=1e-6, atol=1e-12 * np.abs(m).max())


@pytest.mark.parametrize("psi", [0.3, 1.2, 2.5, -2.0])
def test_the_ring_is_rotation_invariant(psi):
    p = _params(60.0)
    rho = 7.0
    m0 = _iterate(_j(p, rho, 0.0), p)
    m = _iterate(_j(p, rho * math.cos(psi), rho * math.sin(psi)), p)
    for blk in (slice(0, 2), slice(2, 4)):
        assert np.trace(m[blk, blk]) == pytest.approx(np.trace(m0[blk, blk]), rel=1e-9)


@pytest.mark.parametrize("h, alpha", [(20.0, 0.0), (50.0, 0.5), (50.0, 1.0), (120.0, 0.25),
                                      (200.0, 0.75)])
def test_rho_ss_is_the_global_minimum_of_a_brute_force(h, alpha):
    p = _params(h)
    s = steady_state(p, alpha, geometry="plane")
    assert s.converged and s.geometry == "plane"
    rhos = np.linspace(0.0, 4.0 * h, 4001)
    b = plane_steady_state_weighted(rhos, alpha, p)
    assert np.all(np.isfinite(b))
    assert s.pcrb_weighted <= b.min() * (1 + 1e-9)
    i = int(np.argmin(b))
    assert abs(s.x_ss_m - rhos[i]) <= 2 * (rhos[1] - rhos[0]) + 1e-3 * h
    m = _iterate(_j(p, max(s.x_ss_m, 1e-6), 0.0), p)
    assert s.pcrb_pos_m2 == pytest.approx(m[0, 0] + m[1, 1], rel=1e-7)
    assert s.pcrb_vel_m2ps2 == pytest.approx(m[2, 2] + m[3, 3], rel=1e-7)


def test_nadir_is_the_limit_from_outside():
    # at ρ = 0 the bound is evaluated as its limit ρ → 0⁺ (finite and continuous)
    p = _params(40.0)
    b = plane_steady_state_weighted(np.array([0.0, 1e-6, 1e-3]), 0.5, p)
    assert np.all(np.isfinite(b))
    assert b[0] == pytest.approx(b[1], rel=1e-9) and b[1] == pytest.approx(b[2], rel=1e-3)


def test_plane_bound_is_above_the_line_bound():
    # the plane adds the y axis, whose velocity only the position track observes at v = 0
    # (Doppler sees the radial velocity, errata E23): its velocity bound is far larger
    for h in (20.0, 100.0):
        p = _params(h)
        line = steady_state(p, 0.5)
        plane = steady_state(p, 0.5, geometry="plane")
        assert plane.pcrb_weighted > line.pcrb_weighted


def test_unknown_geometry_is_refused():
    with pytest.raises(ParameterError, match="geometry='cube'.*line, plane"):
        steady_state(_params(), 0.5, geometry="cube")


def test_cli_plane_json(capsys):
    main(["steady-state", "--geometry", "plane", "--altitude", "50", "--alpha", "0.5",
          "--json"])
    out = json.loads(capsys.readouterr().out)
    s = steady_state(_params(50.0), 0.5, geometry="plane")
    assert out["geometry"] == "plane"
    assert out["x_ss_m"] == pytest.approx(s.x_ss_m, rel=1e-12)
    assert out["pcrb_weighted"] == pytest.approx(s.pcrb_weighted, rel=1e-12)


def test_cli_bad_geometry_exits_2(capsys):
    with pytest.raises(SystemExit) as e:
        main(["steady-state", "--geometry", "cube"])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "geometry" in err[0]
