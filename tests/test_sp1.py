"""Tests of uavisac.design.sp1: the measurement-MSE-only case (SP1), paper Sec. III-B.

Every claim of Lemma 1 and Proposition 1 is checked against independent references written
here from the paper's printed formulas: a NumPy and a 50-digit mpmath implementation of
g(x, 0), brute-force minimisation (dense grid + golden-section refinement in mpmath), sympy
derivations of the closed forms and of the coefficients of eq. ``rhocof``.
"""

from __future__ import annotations

import math

import mpmath as mp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import lightness
from uavisac.bounds import crb_pos, crb_vel
from uavisac.design import sp1
from uavisac.design.sp1 import OptimalState, optimal_state
from uavisac.model import rate_bps_hz
from uavisac.params import ParameterError, SystemParams

C = 3e8
FC = 30e9
A2 = 1.2e-7
A3 = 600.0
# P_A N_sym N_t N_r β_r / σ², paper table, by hand
K_RADAR = 10.0 * 1e4 * 32 * 32 * (1e-4 * 100 / (64 * math.pi**3)) / 1e-11
H_TILDE_PAPER = 40.25  # the paper's H~ (Sec. IV, Fig. 2b)


def _params(h, a1=1.0, alpha=0.5):
    return SystemParams(altitude_m=h, a1=a1, alpha=alpha, rate_threshold_bps_hz=0.0)


# -------------------------------------------------------------- independent references
def g_np(x, h, alpha, a1):
    """g(x, 0) from the printed ι, κ, ν (formu::Hne) and σ_i² (predMeaNoiVar), NumPy."""
    x = np.asarray(x, float)
    d2 = x * x + h * h
    iota2 = h * h / d2**2
    kappa2 = 4 * x * x / (C * C * d2)
    nu2 = 4 * FC * FC * x * x / (C * C * d2)
    s1 = a1**2 * d2**3 / (K_RADAR * h * h)
    s2 = A2**2 * d2**2 / K_RADAR
    s3 = A3**2 * d2**2 / K_RADAR
    crbx = 1.0 / (iota2 / s1 + kappa2 / s2)
    if alpha == 1.0:
        return crbx
    with np.errstate(divide="ignore"):
        crbv = s3 / nu2
    return alpha * crbx + (1 - alpha) * crbv


def g_mp(x, h, alpha, a1):
    """The same g(x, 0) in mpmath (current precision)."""
    x, h, alpha, a1 = (mp.mpf(t) for t in (x, h, alpha, a1))
    c, fc, kr, a2, a3 = mp.mpf(C), mp.mpf(FC), mp.mpf(K_RADAR), mp.mpf(A2), mp.mpf(A3)
    d2 = x * x + h * h
    iota2 = h * h / d2**2
    kappa2 = 4 * x * x / (c * c * d2)
    s1 = a1**2 * d2**3 / (kr * h * h)
    s2 = a2**2 * d2**2 / kr
    crbx = 1 / (iota2 / s1 + kappa2 / s2)
    if alpha == 1:
        return crbx
    if x == 0:
        return mp.inf
    nu2 = 4 * fc * fc * x * x / (c * c * d2)
    s3 = a3**2 * d2**2 / kr
    return alpha * crbx + (1 - alpha) * s3 / nu2


def _golden(f, a, b, atol):
    invphi = (mp.sqrt(5) - 1) / 2
    c, d = b - invphi * (b - a), a + invphi * (b - a)
    fc, fd = f(c), f(d)
    while b - a > atol:
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - invphi * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + invphi * (b - a)
            fd = f(d)
    return (a + b) / 2


def brute_force_xstar(h, alpha, a1):
    """Global minimiser of g(x, 0) over x >= 0: grid on [0, 3H], then golden section in mpmath."""
    xs = np.concatenate([[0.0], h * np.logspace(-7, math.log10(3.0), 3000)])
    gs = g_np(xs, h, alpha, a1)
    # every grid point within rounding of the minimum (g is flat there), plus neighbours
    near = np.flatnonzero(gs <= gs.min() * (1 + 1e-10))
    lo, hi = xs[max(near[0] - 2, 0)], xs[min(near[-1] + 2, len(xs) - 1)]
    with mp.workdps(50):
        x = _golden(lambda t: g_mp(t, h, alpha, a1), mp.mpf(lo), mp.mpf(hi),
                    mp.mpf(h) * mp.mpf("1e-16"))
        return float(x)


def _assert_matches_brute_force(h, alpha, a1):
    p = _params(h, a1)
    s = optimal_state(p, alpha)
    ref = brute_force_xstar(h, alpha, a1)
    assert s.converged
    if ref <= 1e-6 * h or s.x_star_m == 0.0:  # x* = 0 (α = 1, ξ <= 0): tolerance ∝ H
        assert abs(s.x_star_m - ref) <= 1e-6 * h, (h, alpha, a1, s.x_star_m, ref)
    else:
        assert s.x_star_m == pytest.approx(ref, rel=1e-6, abs=1e-9 * h), (h, alpha, a1)
    # Proposition 1: x* in [x_l, x_u] (checked on the brute-force minimiser)
    xl, xu = s.x_lower_m, s.x_upper_m
    assert xl * (1 - 1e-9) - 1e-9 * h <= ref <= xu * (1 + 1e-9) + 1e-9 * h
    return s, ref


# --------------------------------------------------------------- ξ(H) and H~ (erratum E2)
def test_xi_requires_c_squared():
    """Evidence for erratum E2: ξ(H) = 4 a_1² H² - 5 c² a_2², not 4 a_1² H² - 5 c a_2²."""
    p = SystemParams()
    assert sp1.xi(p) == pytest.approx(4 * 50.0**2 - 5 * (C * A2) ** 2, rel=1e-12)  # 3520 m²
    assert sp1.xi(p) == pytest.approx(3520.0, rel=1e-12)
    h_c2 = math.sqrt(5 * C**2 * A2**2 / 4)  # root of the corrected ξ, a_1 = 1
    h_c1 = math.sqrt(5 * C * A2**2 / 4)  # root of the printed ξ
    assert h_c2 == pytest.approx(H_TILDE_PAPER, abs=0.005)
    assert h_c1 == pytest.approx(2.32e-3, rel=0.01)  # 2.3 mm: not the paper's H~
    assert sp1.critical_altitude_m(p) == pytest.approx(h_c2, rel=1e-12)
    # brute force: the α = 1 optimum leaves x = 0 exactly at H~ (paper Fig. 2b)
    assert brute_force_xstar(h_c2 * 0.99, 1.0, 1.0) < 1e-6 * h_c2
    assert brute_force_xstar(h_c2 * 1.01, 1.0, 1.0) > 0.05 * h_c2


def test_chi_bar_and_x_lower():
    p = SystemParams()
    xi_ = 4 * 2500.0 - 5 * 36.0**2
    chib = 2 * math.sqrt(1 + 5 * 36.0**2 / xi_)
    assert sp1.chi_bar(p) == pytest.approx(chib, rel=1e-12)
    assert sp1.x_lower(p) == pytest.approx(50 / math.sqrt(chib), rel=1e-12)
    assert sp1.x_upper(p) == pytest.approx(50 / math.sqrt(2), rel=1e-15)
    low = _params(30.0)  # ξ < 0
    assert sp1.chi_bar(low) == math.inf and sp1.x_lower(low) == 0.0


# ------------------------------------------------------------------------ sympy checks
@pytest.fixture(scope="module")
def sym():
    import sympy as sp

    x, h, c, a1, a2, k, chi = sp.symbols("x H c a1 a2 K chi", positive=True)
    d2 = x**2 + h**2
    s1 = a1**2 * d2**3 / (k * h**2)
    s2 = a2**2 * d2**2 / k
    crbx = 1 / ((h / d2) ** 2 / s1 + (2 * x / (c * sp.sqrt(d2))) ** 2 / s2)
    crbx_chi = sp.simplify(crbx.subs(x, h / sp.sqrt(chi)))
    return dict(sp=sp, x=x, h=h, c=c, a1=a1, a2=a2, k=k, chi=chi, crbx=crbx,
                crbx_chi=crbx_chi, xi=4 * a1**2 * h**2 - 5 * c**2 * a2**2)


def test_chi1_is_stationary_point_of_crb_x(sym):
    """Prop. 1 (α = 1): χ_1 solves ξ χ³ - 12 a_1² H² χ - 8 a_1² H² = 0, the stationarity of
    CRB_x in χ = (H/x)²; the trigonometric form of the paper is its largest root."""
    sp, chi, h, a1 = sym["sp"], sym["chi"], sym["h"], sym["a1"]
    num = sp.numer(sp.together(sp.diff(sym["crbx_chi"], chi)))
    cubic = sym["xi"] * chi**3 - 12 * a1**2 * h**2 * chi - 8 * a1**2 * h**2
    assert sp.rem(sp.Poly(num, chi), sp.Poly(cubic, chi)).is_zero
    for hh, aa in ((50.0, 1.0), (45.0, 1.0), (300.0, 0.15), (500.0, 0.15)):
        p = _params(hh, aa)
        c1 = sp1.chi1(p)
        xi_ = 4 * aa**2 * hh**2 - 5 * (C * A2) ** 2
        roots = np.roots([xi_, 0.0, -12 * aa**2 * hh**2, -8 * aa**2 * hh**2])
        assert c1 == pytest.approx(max(r.real for r in roots if abs(r.imag) < 1e-9), rel=1e-12)
        assert 2.0 <= c1 < sp1.chi_bar(p)  # hence x_l < x_1 <= x_u


def _paper_rho(sym, corrected):
    sp, h, c, a1, a2 = sym["sp"], sym["h"], sym["c"], sym["a1"], sym["a2"]
    r0 = a1**4 * h**4
    r2 = 288 * r0
    r1 = 2 * r2 / 3
    r5 = 24 * a2**2 * c**2 * sp.sqrt(r0)
    r3 = r1 + 3 * r5 / 2
    if corrected:  # erratum E3
        r4 = 48 * r0 + 17 * r5 / 6
        r7 = -(a2**2) * c**2 * sym["xi"]
        r6 = 3 * r7
        return [48 * r0, r1, r2, r3, r4, r5, r6, r7]
    r4 = 48 * r0 + 17 * r5 / 4
    xi_printed = 4 * a1**2 * h**2 - 5 * c * a2**2
    r7 = a2**2 * xi_printed
    r6 = -3 * r7
    return [0, r1, r2, r3, r4, r5, r6, r7]


def test_rhocof_coefficients_against_sympy(sym):
    """Evidence for erratum E3: the paper's CRB^(2)_x(χ) is d²CRB_x/dχ²; of eq. ``rhocof``,
    ρ_1, ρ_2, ρ_3, ρ_5 and B are right, ρ_4 must be 48ρ_0 + 17ρ_5/6 (not /4), ρ_6 = 3ρ_7 =
    -3 a_2² c² ξ (not -3ρ_7 = -3 a_2² ξ), and the sum needs the constant term 48 ρ_0."""
    sp, chi, h, c, a1, a2, k = (sym[n] for n in ("sp", "chi", "h", "c", "a1", "a2", "k"))
    b = 2 * a1**2 * a2**2 * c**2 * h**6 / k  # B with σ²/(N_r N_t P_A β_r N_sym) = 1/K
    den = chi**4 * (a2**2 * c**2 * chi**3 + 4 * a1**2 * h**2 * (chi + 1) ** 2) ** 3
    d2 = sp.diff(sym["crbx_chi"], chi, 2)
    poly = sp.Poly(sp.cancel(d2 * den / (b * (chi + 1) ** 3)), chi)
    true = [sp.expand(poly.coeff_monomial(chi**j)) for j in range(8)]
    assert poly.degree() == 7
    corrected = _paper_rho(sym, corrected=True)
    printed = _paper_rho(sym, corrected=False)
    for j in range(8):
        assert sp.simplify(true[j] - corrected[j]) == 0, j
    ok = [sp.simplify(true[j] - printed[j]) == 0 for j in range(8)]
    assert ok == [False, True, True, True, False, True, False, False]
    # with ξ <= 0 every (corrected) coefficient is >= 0: ρ_0..ρ_5 > 0 always, ρ_6, ρ_7 ∝ -ξ
    for j in range(6):
        assert all(t.is_positive for t in sp.Add.make_args(sp.expand(true[j])))
    assert sp.simplify(true[6] / sym["xi"]) == -3 * a2**2 * c**2
    assert sp.simplify(true[7] / sym["xi"]) == -(a2**2) * c**2


def test_lemma1_proof_uses_chi_convexity_not_x_convexity(sym):
    """Evidence for erratum E4: d²CRB_x/dx² (what convexity in x needs) differs from the
    paper's d²CRB_x/dχ²; d²/dx² = CRB_χχ (dχ/dx)² + CRB_χ d²χ/dx² and CRB_χ < 0 for χ < χ_1."""
    sp, x, chi, h = sym["sp"], sym["x"], sym["chi"], sym["h"]
    dxx = sp.diff(sym["crbx"], x, 2).subs(x, h / sp.sqrt(chi))
    dcc = sp.diff(sym["crbx_chi"], chi, 2)
    dc = sp.diff(sym["crbx_chi"], chi)
    chain = dcc * (2 * chi**sp.Rational(3, 2) / h) ** 2 + dc * 6 * chi**2 / h**2
    assert sp.simplify(dxx - chain) == 0
    vals = {sym["a1"]: 1, sym["a2"]: sp.Rational(12, 10**8), sym["c"]: 3 * 10**8, sym["k"]: 1,
            h: 50}
    assert sp.N((dxx / dcc).subs(vals).subs(chi, 3)) != pytest.approx(1.0)


# -------------------------------------------------------------- Lemma 1 numerically
def _d2_num(f, x, rel=1e-3):
    hstep = rel * x
    return (f(x + hstep) - 2 * f(x) + f(x - hstep)) / hstep**2


@pytest.mark.parametrize("a1", [0.15, 1.0])
def test_lemma1_g_convex_on_x_lower_to_infinity(a1):
    """g(x, 0) has g'' > 0 on [x_l, ∞) for every α: 40-digit second differences of the
    reference g on a grid of altitudes (including both sides of H~) and positions."""
    h_tilde = math.sqrt(5) * C * A2 / (2 * a1)
    hs = np.concatenate([np.geomspace(1, 500, 30), [h_tilde * (1 - 1e-4), h_tilde * (1 + 1e-4)]])
    with mp.workdps(40):
        for h in hs:
            p = _params(h, a1)
            xl = sp1.x_lower(p)
            xs = np.geomspace(max(xl * (1 + 1e-6), 1e-4 * h), 50 * h, 40)
            for alpha in (0.0, 0.5, 1.0):
                for x in xs:
                    xm, st_ = mp.mpf(x), mp.mpf(x) * mp.mpf("1e-8")
                    d2 = (g_mp(xm + st_, h, alpha, a1) - 2 * g_mp(xm, h, alpha, a1)
                          + g_mp(xm - st_, h, alpha, a1))
                    assert d2 > 0, (h, a1, alpha, x)


def test_lemma1_x_convexity_polynomial(sym):
    """d²CRB_x/dx² = (positive factor) · Q(χ), χ = (H/x)²: Q has no root in (0, χ̄] (Lemma 1
    holds), its only positive root lies well beyond χ̄ (x_l is conservative)."""
    sp, x, chi, h = sym["sp"], sym["x"], sym["chi"], sym["h"]
    dxx = sp.factor(sp.simplify(sp.diff(sym["crbx"], x, 2).subs(x, h / sp.sqrt(chi))))
    q = [f for f in sp.Mul.make_args(sp.numer(dxx)) if sp.Poly(f, chi).degree() == 7]
    assert len(q) == 1
    qfun = sp.lambdify((h, sym["a1"], sym["a2"], sym["c"]), sp.Poly(q[0], chi).all_coeffs())
    for a1 in (0.15, 1.0):
        for hh in np.geomspace(1, 500, 400):
            roots = np.roots(np.array(qfun(hh, a1, A2, C), float))
            pos = [r.real for r in roots if abs(r.imag) <= 1e-9 * abs(r) and r.real > 0]
            chib = sp1.chi_bar(_params(hh, a1))
            assert all(r > chib for r in pos), (a1, hh, pos, chib)
            if math.isfinite(chib):
                assert len(pos) == 1 and pos[0] > 2 * chib


def test_lemma1_chi_polynomial_positive_at_chi_bar(sym):
    """The paper's proof step: (corrected) Σ ρ_j χ^j has exactly one positive root (Descartes)
    and it lies beyond χ̄, i.e. CRB^(2)_x(χ̄) > 0 (d²/dχ²)."""
    sp = sym["sp"]
    coeffs = sp.lambdify((sym["h"], sym["a1"], sym["a2"], sym["c"]),
                         _paper_rho(sym, corrected=True)[::-1])
    for a1 in (0.15, 1.0):
        for hh in np.geomspace(1, 500, 400):
            chib = sp1.chi_bar(_params(hh, a1))
            co = np.array(coeffs(hh, a1, A2, C), float)
            roots = np.roots(co)
            pos = [r.real for r in roots if abs(r.imag) <= 1e-9 * abs(r) and r.real > 0]
            if math.isfinite(chib):
                assert len(pos) == 1 and pos[0] > chib, (a1, hh, pos, chib)
                assert np.polyval(co, chib) > 0
            else:
                assert pos == []


def test_lemma1_x_lower_is_conservative_and_crb_x_not_convex_near_zero():
    """For ξ > 0 CRB_x is concave near x = 0 (so some x_l > 0 is needed), convex from x_l on."""
    h, a1 = 50.0, 1.0
    xl = sp1.x_lower(_params(h, a1))
    f = lambda t: g_np(t, h, 1.0, a1)  # noqa: E731
    assert _d2_num(f, 0.05 * h) < 0
    xs = np.geomspace(1e-3 * h, xl, 2000)
    d2 = _d2_num(f, xs)
    x_inflection = xs[np.argmax(d2 > 0)]
    assert 0 < x_inflection < xl


# ---------------------------------------------------------- Proposition 1 vs brute force
GRID_H = [1.0, 3.0, 10.0, 25.0, 40.0, 40.2, 40.3, 45.0, 50.0, 80.0, 120.0, 200.0, 268.0,
          268.5, 300.0, 420.0, 500.0]
GRID_ALPHA = [0.0, 1e-6, 0.1, 0.25, 0.5, 0.75, 0.9, 0.999, 1 - 1e-9, 1.0]


@pytest.mark.parametrize("a1", [0.15, 1.0])
def test_x_star_matches_brute_force_grid(a1):
    for h in GRID_H:
        for alpha in GRID_ALPHA:
            _assert_matches_brute_force(h, alpha, a1)


@settings(max_examples=120, deadline=None)
@given(h=st.floats(1.0, 500.0), alpha=st.floats(0.0, 1.0), a1=st.sampled_from([0.15, 1.0]))
def test_x_star_matches_brute_force_hypothesis(h, alpha, a1):
    _assert_matches_brute_force(h, alpha, a1)


@pytest.mark.parametrize("h,a1", [(50.0, 1.0), (45.0, 1.0), (150.0, 1.0), (400.0, 0.15)])
def test_prop1_sign_of_g_prime_outside_bracket(h, a1):
    """g'(x, 0) < 0 on (0, x_l) and g'(x_u, 0) >= 0 (proof of Prop. 1), by finite
    differences; in fact g' < 0 already up to x_1 = argmin CRB_x (a tighter bracket)."""
    p = _params(h, a1)
    xl, xu, x1 = sp1.x_lower(p), sp1.x_upper(p), sp1.x_star_alpha1(p)
    for alpha in (0.0, 0.3, 0.7, 1.0):
        f = lambda t, al=alpha: g_np(t, h, al, a1)  # noqa: E731
        xs = np.linspace(1e-3 * h, x1 * (1 - 1e-3), 200)
        dg = (f(xs * (1 + 1e-6)) - f(xs * (1 - 1e-6))) / (2e-6 * xs)
        assert np.all(dg < 0)
        assert np.all(xs[xs < xl] < x1)
        dgu = (f(xu * (1 + 1e-6)) - f(xu * (1 - 1e-6))) / (2e-6 * xu)
        assert dgu >= -1e-9 * abs(f(xu)) / xu


def test_closed_form_alpha0_and_fixed_angle():
    for h in (10.0, 50.0, 200.0):
        s = optimal_state(_params(h), 0.0)
        assert s.method == "closed-form alpha=0" and s.iterations == 0
        assert s.x_star_m == pytest.approx(h / math.sqrt(2), rel=1e-15)
        assert s.phi_star_deg == pytest.approx(54.7356103, abs=1e-6)  # arctan √2
        assert s.phi_star_deg == pytest.approx(math.degrees(math.atan(math.sqrt(2))), rel=1e-14)


@pytest.mark.parametrize("h,a1", [(30.0, 1.0), (40.0, 1.0), (41.0, 1.0), (50.0, 1.0),
                                  (200.0, 1.0), (100.0, 0.15), (300.0, 0.15)])
def test_closed_form_alpha1(h, a1):
    s = optimal_state(_params(h, a1), 1.0)
    assert s.method == "closed-form alpha=1"
    ref = brute_force_xstar(h, 1.0, a1)
    xi_ = 4 * a1**2 * h**2 - 5 * (C * A2) ** 2
    if xi_ <= 0:
        assert s.x_star_m == 0.0 and s.phi_star_deg == 90.0 and ref < 1e-7 * h
        assert s.crb_vel_m2ps2 == math.inf
    else:
        assert s.x_star_m == pytest.approx(ref, rel=1e-9)
        assert s.phi_star_deg < 90.0


# --------------------------------------------------------------------- derivatives
@settings(max_examples=60, deadline=None)
@given(h=st.floats(1.0, 500.0), alpha=st.floats(0.0, 1.0), a1=st.sampled_from([0.15, 1.0]),
       r=st.floats(0.01, 5.0))
def test_objective_derivatives_match_mpmath_differentiation(h, alpha, a1, r):
    x = r * h
    g1, g2 = sp1.objective_derivatives(x, alpha, _params(h, a1))
    with mp.workdps(40):
        f = lambda t: g_mp(t, h, alpha, a1)  # noqa: E731
        d1 = float(mp.diff(f, mp.mpf(x), 1))
        d2 = float(mp.diff(f, mp.mpf(x), 2))
    scale1 = abs(d1) + 1e-12 * float(f(x)) / x
    assert abs(g1 - d1) <= 1e-9 * scale1
    assert g2 == pytest.approx(d2, rel=1e-8, abs=1e-12 * float(f(x)) / x**2)


def test_objective_derivatives_match_central_differences():
    p = _params(50.0)
    for alpha in (0.0, 0.5, 1.0):
        for x in (5.0, 20.0, 28.0, 40.0, 90.0):
            hs = 1e-4 * x
            f = lambda t, al=alpha: float(sp1.objective(t, al, p))  # noqa: E731
            g1, g2 = sp1.objective_derivatives(x, alpha, p)
            assert g1 == pytest.approx((f(x + hs) - f(x - hs)) / (2 * hs), rel=1e-6)
            assert g2 == pytest.approx((f(x + hs) - 2 * f(x) + f(x - hs)) / hs**2, rel=1e-4)


# ----------------------------------------------------------------------- result object
def test_optimal_state_fields():
    p = SystemParams(alpha=0.5)
    s = optimal_state(p)
    assert isinstance(s, OptimalState)
    assert s.alpha == 0.5 and s.altitude_m == 50.0 and s.method == "newton"
    assert s.v_star_mps == 0.0 and s.converged and 0 < s.iterations < 50
    assert s.phi_star_deg == pytest.approx(math.degrees(math.atan(50.0 / s.x_star_m)))
    k = p.constants()
    assert s.crb_pos_m2 == pytest.approx(float(crb_pos(s.x_star_m, k)), rel=1e-14)
    assert s.crb_vel_m2ps2 == pytest.approx(float(crb_vel(s.x_star_m, 0.0, k)), rel=1e-14)
    assert s.rate_bps_hz == pytest.approx(float(rate_bps_hz(s.x_star_m, k)), rel=1e-14)
    ref = brute_force_xstar(50.0, 0.5, 1.0)
    assert s.x_star_m == pytest.approx(ref, rel=1e-9)
    assert s.x_lower_m < s.x_star_m < s.x_upper_m
    d = s.to_dict()
    assert list(d)[:6] == ["x_star_m", "v_star_mps", "phi_star_deg", "crb_pos_m2",
                           "crb_vel_m2ps2", "rate_bps_hz"]
    with pytest.raises(AttributeError):
        s.x_star_m = 1.0  # frozen
    # alpha given explicitly overrides params.alpha
    assert optimal_state(p, 0.0).x_star_m == pytest.approx(50 / math.sqrt(2))


def test_alpha_monotonicity_position_velocity_tradeoff():
    """Paper Sec. IV: φ* increases with α at fixed H (position-velocity trade-off)."""
    p = SystemParams()
    phis = [optimal_state(p, a).phi_star_deg for a in np.linspace(0, 1, 21)]
    assert np.all(np.diff(phis) > 0)


@pytest.mark.parametrize("bad", [-0.1, 1.5, math.nan, math.inf, "0.5", True])
def test_bad_alpha_raises_parameter_error(bad):
    with pytest.raises(ParameterError, match="alpha"):
        optimal_state(SystemParams(), bad)


def test_light_import():
    """SP1 stays quick by what it does not do (no wall-clock threshold: speed targets live
    in benchmarks/): no plotting, array-store, cluster or engine import, no numba
    compilation (its kernels run as plain Python), and no scipy import of its own (scipy
    only comes in through numba)."""
    got = lightness.report("from uavisac.design.sp1 import optimal_state\n"
                           "from uavisac.params import SystemParams\n"
                           "s = optimal_state(SystemParams(), 0.3)\n"
                           "assert 0 < s.x_star_m < 100, s\n")
    assert got == {"heavy": [], "compiled": []}
    src = open(sp1.__file__, encoding="utf-8").read()
    assert "import scipy" not in src and "from scipy" not in src
    assert "matplotlib" not in src.split('"""', 2)[2]
