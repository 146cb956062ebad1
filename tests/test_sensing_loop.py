"""Scenarios with a [waveform] table: the Gaussian model with the waveform's a_i, and the
closed loop on estimates from synthesised echoes (measurement_model = "signal")."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavisac.params import ParameterError, SystemParams
from uavisac.simulation.scenario import Scenario, load_scenario_file
from uavisac.simulation.setup import prepare_run
from uavisac.simulation.simulator import simulate

WAVEFORM = {"kind": "ofdm", "subcarriers": 16, "subcarrier_spacing_hz": 120e3, "symbols": 16}
PARAMS = SystemParams(n_tx=8, n_rx=8, rate_threshold_bps_hz=0.0)


def test_gaussian_with_waveform_uses_its_constants():
    run = prepare_run(PARAMS, Scenario(slots=3, waveform=WAVEFORM), "proposed", None, 0)
    # independent closed forms: a_1 = √6/(π√(N_r²−1)), β = Δf √((K²−1)/12), a_2 = 1/(2√2πβ)
    beta = 120e3 * math.sqrt((16**2 - 1) / 12)
    trms = math.sqrt((16**2 - 1) / 12) / 120e3
    assert run.params.a1 == pytest.approx(math.sqrt(6) / (math.pi * math.sqrt(63)), rel=1e-12)
    assert run.params.a2 == pytest.approx(1 / (2 * math.sqrt(2) * math.pi * beta), rel=1e-12)
    assert run.params.a3 == pytest.approx(1 / (2 * math.sqrt(2) * math.pi * trms), rel=1e-12)
    assert run.params.n_symbols == 256
    # no table: the paper's constants
    assert prepare_run(PARAMS, Scenario(slots=3), "proposed", None, 0).params.a1 == 1.0


def test_signal_closed_loop_tracks_on_the_same_truth():
    sig = simulate(PARAMS, Scenario(slots=8, measurement_model="signal", waveform=WAVEFORM),
                   seed=3)
    gau = simulate(PARAMS, Scenario(slots=8, waveform=WAVEFORM), seed=3)
    np.testing.assert_array_equal(sig.column("object_pos_m"), gau.column("object_pos_m"))
    assert not np.array_equal(sig.column("meas_delay_s"), gau.column("meas_delay_s"))
    # measured delays within 5 √CRB of the truth (SNR ≈ 50 dB here)
    x = sig.column("rel_pos_m")[1:]
    d = np.hypot(x, PARAMS.altitude_m)
    err = sig.column("meas_delay_s")[1:] - 2 * d / 3e8   # the model's c
    k = sig.params.constants()
    assert np.all(np.abs(err) < 5 * np.sqrt(k.var_scale_2 * d**4))
    ep = sig.column("est_pos_m")[1:] - x
    assert np.all(np.abs(ep) < 5 * np.sqrt(sig.column("cov_pos_pos")[1:]))


@pytest.mark.parametrize(("changes", "needle"), [
    ({"measurement_model": "radar"}, "measurement_model='radar'"),
    ({"measurement_model": "signal"}, "needs a [waveform] table"),
    ({"waveform": {"kind": "ofdm", "subcarriers": 4}}, "waveform.subcarrier_spacing_hz"),
    ({"waveform": {"kind": "chirp"}}, "waveform.kind='chirp'"),
    ({"waveform": dict(WAVEFORM, bandwidth_hz=1.0)}, "waveform.bandwidth_hz unknown"),
])
def test_bad_scenarios_refused(changes, needle):
    with pytest.raises(ParameterError, match=None) as info:
        Scenario(**changes)
    assert needle in str(info.value)


def test_scenario_file_and_montecarlo_of_the_signal_model(tmp_path):
    """montecarlo with the signal model: its sums are the geometry's accumulator over
    simulate's trials (an independent sum here, in trial order) and its traces simulate's."""
    from uavisac.engine.montecarlo import run_montecarlo
    from uavisac.simulation.geometry import get_geometry

    f = tmp_path / "s.toml"
    f.write_text('slots = 2\nmeasurement_model = "signal"\n[waveform]\nkind = "single-carrier"'
                 '\nbandwidth_hz = 1e6\nsymbols = 64\n')
    sc = load_scenario_file(f).scenario
    assert sc.waveform == {"kind": "single-carrier", "bandwidth_hz": 1e6, "symbols": 64}
    mc = run_montecarlo(PARAMS, sc, trials=3, seed=4, trace_trials=(2,))
    geom = get_geometry("line")
    expect = np.zeros_like(mc.sums)
    for i in range(3):
        tr = simulate(PARAMS, sc, "proposed", seed=4, trial=i).trace
        for n in range(tr.shape[0]):
            geom.accumulate(expect[n], tr[n], PARAMS.rate_threshold_bps_hz,
                            PARAMS.max_speed_mps)
        if i == 2:
            np.testing.assert_array_equal(mc.trace(2), tr)
    np.testing.assert_allclose(mc.sums, expect, rtol=1e-15, atol=0)
    assert np.isfinite(mc.stats["rmse_pos_m"].values[1:]).all()


def test_doppler_beyond_range_refused_at_the_slot():
    wf = {"kind": "ofdm", "subcarriers": 8, "subcarrier_spacing_hz": 2e3, "symbols": 8}
    # 30 GHz, relative speed ≈ 10 m/s: |μ| up to 2 kHz > Δf/2 = 1 kHz
    sc = Scenario(slots=3, measurement_model="signal", waveform=wf, uav_vel_mps=0.0,
                  uav_pos_m=-60.0)
    with pytest.raises(ParameterError, match="doppler_hz=.* beyond the unambiguous range"):
        simulate(PARAMS, sc, seed=0)


def test_signal_closed_loop_in_the_plane():
    params = PARAMS.replace(n_tx=9, n_rx=9)
    sc = Scenario(slots=6, geometry="plane", measurement_model="signal", waveform=WAVEFORM,
                  object_vy_mps=2.0)
    sig = simulate(params, sc, seed=2)
    gau = simulate(params, sc.replace(measurement_model="gaussian"), seed=2)
    np.testing.assert_array_equal(sig.column("object_x_m"), gau.column("object_x_m"))
    # a 3 × 3 UPA: a_1 = a_4 = √6/(π√8)
    assert sig.params.a4 == pytest.approx(math.sqrt(6) / (math.pi * math.sqrt(8)), rel=1e-12)
    x, y = sig.column("rel_x_m")[1:], sig.column("rel_y_m")[1:]
    az = np.arctan2(y, x)
    err = np.angle(np.exp(1j * (sig.column("meas_azim_rad")[1:] - az)))
    k = sig.params.constants()
    h = sig.column("altitude_m")[1:]
    d2 = x * x + y * y + h * h
    sd = np.sqrt(k.var_scale_4 * d2**3 / (x * x + y * y))
    assert np.all(np.abs(err) < 5 * sd)
