"""Estimators of the sensing layer against their CRB at high SNR, the threshold below it,
blocks of long echoes, and the calibration's fitted a_i.

The CRBs are those of :mod:`uavisac.sensing.crb`, themselves checked against finite-difference
Fisher information in ``test_sensing_crb.py``. 600 trials per case: the RMSE of an efficient
estimator is then within ±3 % (one standard deviation) of √CRB, so a 10 % tolerance is 3σ.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavisac.sensing.arrays import transmit_beam
from uavisac.sensing.calibration import run_calibration
from uavisac.sensing.crb import crb_closed_form
from uavisac.sensing.echo import EchoBatch, plan_blocks
from uavisac.sensing.estimators import estimate_slot
from uavisac.sensing.waveforms import Ofdm, SingleCarrier

TRIALS = 600


def _batch(wf, geometry, snr_db, trials=TRIALS, n_tx=8, n_rx=8, seed=1, span=3000.0):
    rng = np.random.default_rng(seed)
    phi = 1.0 + rng.uniform(-0.05, 0.05, trials)
    az = rng.uniform(-0.02, 0.02, trials) if geometry == "plane" else None
    tau = rng.uniform(0.25, 0.75, trials) * wf.unambiguous_delay_s
    mu = rng.uniform(-0.5, 0.5, trials) * span
    snr = 10 ** (snr_db / 10)
    amp = math.sqrt(snr / (n_tx * n_rx * wf.resource_elements)) * np.exp(
        2j * np.pi * rng.uniform(size=trials))
    b = EchoBatch(wf, n_tx, n_rx, amp, transmit_beam(n_tx, phi, az), phi, tau, mu, 1.0, seed,
                  az)
    truth = {"elevation": phi, "azimuth": az, "delay": tau, "doppler": mu}
    return b, truth, snr


def _ratios(wf, geometry, snr_db, **kw):
    b, truth, snr = _batch(wf, geometry, snr_db, **kw)
    est = estimate_slot(b, None if isinstance(wf, Ofdm) else 3000.0)
    crb = crb_closed_form(snr, truth["elevation"], wf, b.n_rx, geometry)
    return {k: math.sqrt(np.mean((est[k] - truth[k]) ** 2) / np.mean(crb[k])) for k in est}


CASES = [("line", Ofdm(16, 120e3, 16)), ("line", SingleCarrier(1e6, 256, seed=2)),
         ("plane", Ofdm(16, 120e3, 12))]


@pytest.mark.parametrize(("geometry", "wf"), CASES, ids=["line-ofdm", "line-sc", "plane-ofdm"])
def test_rmse_within_ten_percent_of_crb_at_high_snr(geometry, wf):
    ratios = _ratios(wf, geometry, 35.0, n_rx=9 if geometry == "plane" else 8)
    assert set(ratios) == ({"elevation", "delay", "doppler"}
                           | ({"azimuth"} if geometry == "plane" else set()))
    for k, r in ratios.items():
        assert abs(r - 1.0) < 0.10, (k, r)


def test_threshold_region_far_above_crb():
    """Below the threshold (total SNR 0 dB) the matched filter's errors spread over the
    ambiguity range: RMSE many times √CRB (the Gaussian model breaks)."""
    ratios = _ratios(Ofdm(16, 120e3, 16), "line", 0.0, trials=100)
    assert ratios["delay"] > 5 and ratios["doppler"] > 5


def test_blocks_regenerate_and_estimate_like_one_block():
    wf = Ofdm(16, 120e3, 40)
    b, truth, snr = _batch(wf, "line", 35.0, trials=1)
    np.testing.assert_array_equal(b.block(2, 64), b.block(2, 64))
    plan = plan_blocks(wf, b.n_rx, 1, 150_000)
    assert plan.n_blocks > 1
    # many trials, each in blocks: still efficient
    b, truth, snr = _batch(wf, "line", 35.0, trials=150)
    est = {k: [] for k in ("elevation", "delay", "doppler")}
    for i in range(b.trials):
        one = EchoBatch(wf, b.n_tx, b.n_rx, b.amplitude[i:i + 1], b.beam[i:i + 1],
                        b.elevation_rad[i:i + 1], b.delay_s[i:i + 1], b.doppler_hz[i:i + 1],
                        1.0, i)
        e = estimate_slot(one, memory_bytes=150_000)
        for k in est:
            est[k].append(e[k][0])
    crb = crb_closed_form(snr, truth["elevation"], wf, b.n_rx)
    for k in est:
        r = math.sqrt(np.mean((np.array(est[k]) - truth[k]) ** 2) / np.mean(crb[k]))
        assert 0.75 < r < 1.25, (k, r)


def test_calibration_fits_the_closed_forms():
    res = run_calibration(Ofdm(16, 120e3, 16), 8, 8, "line", snr_db=(-5, 30, 35, 40, 45),
                          trials=400, seed=3)
    for name, m in res["measurements"].items():
        assert m["a_fitted"] == pytest.approx(m["a_closed_form"], rel=0.05), name
        assert m["a_ci"][0] < m["a_closed_form"] < m["a_ci"][1], name
        assert m["threshold_snr_db"] == -5.0, name
        assert m["outlier_rate"] == 0.0
    assert res["paper"]["implied_time_bandwidth"] == pytest.approx(176, rel=0.01)
