"""Tests of uavisac.params: defaults (paper Sec. IV), validation and derived quantities.

Expected values are computed here by hand from the paper's table, never by the code under
test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavisac.params import (
    PARAM_SPECS,
    ModelConstants,
    ParameterError,
    SystemParams,
    check_alpha,
    dbm_to_w,
    parse_param_assignments,
)

# Paper Sec. IV, by hand: P_A = 40 dBm = 10 W, σ² = σ_C² = -80 dBm = 1e-11 W, λ = 0.01 m.
P_A_W = 10.0
NOISE_W = 1e-11
LAMBDA_M = 0.01
C = 3e8


def test_defaults_match_paper_table():
    p = SystemParams()
    assert p.tx_power_dbm == 40.0
    assert p.n_symbols == 10_000
    assert p.slot_s == 0.2
    assert p.carrier_hz == 30e9
    assert p.radar_noise_dbm == -80.0
    assert p.comm_noise_dbm == -80.0
    assert p.rate_threshold_bps_hz == 11.0
    assert p.process_noise == 5.0
    assert p.rcs_m2 == 100.0
    assert p.n_tx == 32 and p.n_rx == 32
    assert p.a1 == 1.0 and p.a2 == 1.2e-7 and p.a3 == 600.0
    assert p.altitude_m == 50.0
    assert 0.0 <= p.alpha <= 1.0
    assert p.max_speed_mps > 0.0
    assert isinstance(p.n_tx, int) and isinstance(p.n_symbols, int)


def test_every_field_is_documented():
    assert set(SystemParams.names()) == set(PARAM_SPECS)
    for spec in PARAM_SPECS.values():
        assert spec.unit and spec.meaning and spec.symbol


def test_unit_conversions_by_hand():
    assert dbm_to_w(40.0) == pytest.approx(10.0, rel=1e-15)
    assert dbm_to_w(-80.0) == pytest.approx(1e-11, rel=1e-15)
    assert dbm_to_w(30.0) == pytest.approx(1.0, rel=1e-15)
    p = SystemParams()
    assert p.tx_power_w == pytest.approx(P_A_W, rel=1e-14)
    assert p.radar_noise_w == pytest.approx(NOISE_W, rel=1e-14)
    assert p.comm_noise_w == pytest.approx(NOISE_W, rel=1e-14)


def test_derived_wavelength_beta_r_and_radar_constant():
    p = SystemParams()
    assert p.wavelength_m == pytest.approx(0.01, rel=1e-15)  # the paper's λ = 0.01 m
    # β_r = λ² ε / (64 π³) = 1e-4 * 100 / (64 π³) = 5.0393e-6 m⁴
    assert p.beta_r == pytest.approx(1e-2 / (64.0 * math.pi**3), rel=1e-14)
    assert p.beta_r == pytest.approx(5.0393e-6, rel=1e-4)
    k_radar = P_A_W * 1e4 * 32 * 32 * (1e-2 / (64 * math.pi**3)) / NOISE_W
    assert p.radar_snr_const == pytest.approx(k_radar, rel=1e-13)


def test_derived_comm_constant_max_rate_and_qos_radius():
    p = SystemParams()
    snr_const = P_A_W * 32 * LAMBDA_M**2 / (16 * math.pi**2 * NOISE_W)
    assert p.snr_const_m2 == pytest.approx(snr_const, rel=1e-13)
    assert p.max_rate_bps_hz == pytest.approx(math.log2(1 + snr_const / 50.0**2), rel=1e-13)
    # x_c = (P_A λ² N_t / (16 π² σ_C² (2^γ - 1)) - H²)^(1/2): by hand 86.02 m
    x_c = math.sqrt(10 * 1e-4 * 32 / (16 * math.pi**2 * 1e-11 * (2**11 - 1)) - 2500.0)
    assert x_c == pytest.approx(86.02, abs=0.01)
    assert p.qos_radius_m == pytest.approx(x_c, rel=1e-12)
    assert SystemParams(rate_threshold_bps_hz=0.0).qos_radius_m == math.inf


def test_constants_are_consistent_with_params():
    p = SystemParams(altitude_m=80.0, a1=0.5, alpha=0.3)
    k = p.constants()
    assert isinstance(k, ModelConstants)
    kr = P_A_W * 1e4 * 1024 * (1e-2 / (64 * math.pi**3)) / NOISE_W
    assert k.var_scale_1 == pytest.approx(0.25 / kr, rel=1e-13)
    assert k.var_scale_2 == pytest.approx(1.44e-14 / kr, rel=1e-13)
    assert k.var_scale_3 == pytest.approx(3.6e5 / kr, rel=1e-13)
    assert (k.altitude_m, k.alpha, k.c_mps, k.carrier_hz) == (80.0, 0.3, C, 30e9)


@pytest.mark.parametrize("name", ["altitude_m", "slot_s", "carrier_hz", "rcs_m2", "a1", "a2",
                                  "a3", "max_speed_mps"])
@pytest.mark.parametrize("value", [0.0, -1.0])
def test_positive_parameters_rejected_when_not_positive(name, value):
    with pytest.raises(ParameterError) as e:
        SystemParams(**{name: value})
    assert name in str(e.value) and repr(value) in str(e.value)


@pytest.mark.parametrize("name", ["n_tx", "n_rx", "n_symbols"])
@pytest.mark.parametrize("value", [0, -3])
def test_counts_below_one_rejected(name, value):
    with pytest.raises(ParameterError) as e:
        SystemParams(**{name: value})
    assert name in str(e.value) and str(value) in str(e.value)


def test_count_must_be_integer():
    with pytest.raises(ParameterError, match=r"n_tx=2\.5"):
        SystemParams(n_tx=2.5)
    assert SystemParams(n_tx=16.0).n_tx == 16


@pytest.mark.parametrize("value", [-0.1, 1.1, -1e-12, 2.0])
def test_alpha_outside_unit_interval_rejected(value):
    with pytest.raises(ParameterError) as e:
        SystemParams(alpha=value)
    assert "alpha" in str(e.value) and repr(value) in str(e.value)


@pytest.mark.parametrize("value", [0.0, 1.0])
def test_alpha_endpoints_allowed(value):
    assert SystemParams(alpha=value).alpha == value


@pytest.mark.parametrize("name", ["altitude_m", "tx_power_dbm", "alpha", "a2", "n_tx",
                                  "process_noise"])
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_rejected(name, value):
    with pytest.raises(ParameterError) as e:
        SystemParams(**{name: value})
    assert name in str(e.value) and "finite" in str(e.value)


@pytest.mark.parametrize("value", ["50", None, True])
def test_non_numbers_rejected(value):
    with pytest.raises(ParameterError, match="altitude_m"):
        SystemParams(altitude_m=value)


def test_negative_process_noise_and_threshold_rejected():
    with pytest.raises(ParameterError, match="process_noise=-1"):
        SystemParams(process_noise=-1.0)
    with pytest.raises(ParameterError, match="rate_threshold_bps_hz=-1"):
        SystemParams(rate_threshold_bps_hz=-1.0)


def test_rate_threshold_above_rate_right_above_rejected():
    rmax = math.log2(1 + 10 * 32 * 1e-4 / (16 * math.pi**2 * 1e-11) / 2500.0)  # ≈ 12.98
    assert rmax == pytest.approx(12.98, abs=0.01)
    SystemParams(rate_threshold_bps_hz=rmax * (1 - 1e-9))
    with pytest.raises(ParameterError) as e:
        SystemParams(rate_threshold_bps_hz=rmax + 0.01)
    msg = str(e.value)
    assert "rate_threshold_bps_hz" in msg and repr(rmax + 0.01) in msg
    # the threshold becomes infeasible at a higher altitude
    with pytest.raises(ParameterError, match="rate_threshold_bps_hz"):
        SystemParams(altitude_m=100.0)  # log2(1 + 2026) ≈ 10.99 < 11


def test_unknown_name_suggests_closest():
    with pytest.raises(ParameterError) as e:
        SystemParams.from_mapping({"altitude": 60.0})
    assert "'altitude'" in str(e.value) and "did you mean 'altitude_m'" in str(e.value)
    with pytest.raises(ParameterError, match="did you mean 'alpha'"):
        parse_param_assignments(["alpah=0.3"])
    with pytest.raises(ParameterError, match="unknown parameter 'zzzzzz'"):
        SystemParams.from_mapping({"zzzzzz": 1})


def test_from_mapping_replace_and_to_dict():
    p = SystemParams.from_mapping({"altitude_m": 60, "n_tx": 16})
    assert p.altitude_m == 60.0 and isinstance(p.altitude_m, float)
    assert p.n_tx == 16
    q = p.replace(alpha=0.9)
    assert q.alpha == 0.9 and q.altitude_m == 60.0 and p.alpha != 0.9
    d = q.to_dict()
    assert list(d) == list(SystemParams.names()) and d["alpha"] == 0.9
    with pytest.raises(ParameterError, match="alpha"):
        p.replace(alpha=3.0)
    with pytest.raises(AttributeError):
        p.alpha = 0.1  # frozen


def test_parse_param_assignments():
    out = parse_param_assignments(["altitude_m=70", "n_tx=8", " alpha =0.25"])
    assert out == {"altitude_m": 70.0, "n_tx": 8, "alpha": 0.25}
    assert isinstance(out["n_tx"], int)
    with pytest.raises(ParameterError, match="NAME=VALUE"):
        parse_param_assignments(["altitude_m"])
    with pytest.raises(ParameterError, match=r"altitude_m='abc'"):
        parse_param_assignments(["altitude_m=abc"])



@pytest.mark.parametrize("alpha,expected", [(0, 0.0), (1, 1.0), (0.25, 0.25),
                                            (np.float32(0.5), 0.5), (np.int64(1), 1.0)])
def test_check_alpha_accepts_reals_in_the_unit_interval(alpha, expected):
    a = check_alpha(alpha)
    assert type(a) is float and a == expected


@pytest.mark.parametrize("alpha,what", [(True, "is not a number"), ("0.5", "is not a number"),
                                        (None, "is not a number"), (-0.1, "out of range"),
                                        (1.5, "out of range"), (math.nan, "out of range"),
                                        (math.inf, "out of range")])
def test_check_alpha_names_the_parameter_and_the_range(alpha, what):
    with pytest.raises(ParameterError, match=rf"^parameter alpha=.* {what}; allowed: \[0, 1\]$"):
        check_alpha(alpha)


def test_solver_and_steady_state_share_the_alpha_check():
    from uavisac.bounds.steady_state import steady_state
    from uavisac.design.sp1 import optimal_state

    for solve in (optimal_state, steady_state):
        with pytest.raises(ParameterError, match=r"^parameter alpha=2 out of range"):
            solve(SystemParams(), alpha=2)
