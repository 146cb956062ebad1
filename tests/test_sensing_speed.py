"""The faster signal-level paths (issue 20, "Speed"): the BLAS contractions ("matmul") and
the compiled chain ("numba", rocket-fft) against the code before them ("einsum"); one noise
stream per trial, so a trial's echo and estimates do not depend on the batch it is in; the
signal-model Monte Carlo's sums the same for any thread count."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavisac.params import ParameterError, SystemParams
from uavisac.sensing.arrays import transmit_beam
from uavisac.sensing.echo import EchoBatch
from uavisac.sensing.estimators import estimate_slot
from uavisac.sensing.waveforms import Ofdm, SingleCarrier

KEYS = ("elevation", "azimuth", "delay", "doppler")


def _args(wf, n, trials, snr_db, plane=False, seed=0):
    """Inputs of an EchoBatch (all but the seed) at total SNR snr_db, σ² = 1."""
    rng = np.random.default_rng(seed)
    phi = np.deg2rad(60.0) + rng.uniform(-0.05, 0.05, trials)
    az = rng.uniform(-0.3, 0.3, trials) if plane else None
    tau = rng.uniform(0.25, 0.75, trials) * wf.unambiguous_delay_s
    mu = rng.uniform(-0.3, 0.3, trials) * wf.unambiguous_doppler_hz
    snr = 10.0 ** (snr_db / 10.0)
    amp = math.sqrt(snr / (n * n * wf.resource_elements)) * np.exp(
        2j * np.pi * rng.uniform(size=trials))
    beam = transmit_beam(n, phi + 0.002, None if az is None else az + 0.002)
    return dict(waveform=wf, n_tx=n, n_rx=n, amplitude=amp, beam=beam, elevation_rad=phi,
                delay_s=tau, doppler_hz=mu, noise_w=1.0, azimuth_rad=az)


def _one(args, t):
    return {k: (v[t:t + 1] if isinstance(v, np.ndarray) else v) for k, v in args.items()}


CASES = [
    pytest.param(Ofdm(16, 120e3, 12), 8, False, id="line-ofdm"),
    pytest.param(SingleCarrier(1e6, 128), 8, False, id="line-single-carrier"),
    pytest.param(Ofdm(12, 120e3, 8), 9, True, id="plane-ofdm"),
]


@pytest.mark.parametrize(("wf", "n", "plane"), CASES)
def test_per_trial_seeds_make_each_trial_independent_of_its_batch(wf, n, plane):
    """With one seed per trial, a batch's echo and estimates (matmul) are, bit for bit, those
    of each trial alone with its int seed; and the matmul path equals the einsum path (the
    code before) to rounding."""
    args = _args(wf, n, 5, 40.0, plane)
    seeds = np.array([11, 7, 2**62 + 5, 0, 123456789])
    batch = EchoBatch(**args, seed=seeds)
    est = estimate_slot(batch, method="matmul")
    block = batch.block(0, wf.resource_elements)
    for t in range(5):
        alone = EchoBatch(**_one(args, t), seed=int(seeds[t]))
        np.testing.assert_array_equal(block[t], alone.block(0, wf.resource_elements)[0])
        one = estimate_slot(alone, method="matmul")
        ref = estimate_slot(alone, method="einsum")
        for k in one:
            assert one[k][0] == est[k][t], (k, t)
            assert one[k][0] == pytest.approx(ref[k][0], rel=1e-11, abs=1e-13), (k, t)
    # and they are estimates of the truth (a coarse check: the delay within 5 % of its range)
    assert np.all(np.abs(est["delay"] - args["delay_s"]) < 0.05 * wf.unambiguous_delay_s)


def test_a_batch_seed_array_of_the_wrong_length_is_refused():
    args = _args(Ofdm(8, 120e3, 8), 4, 3, 30.0)
    with pytest.raises(ParameterError, match=r"parameter seed of shape \(2,\)"):
        EchoBatch(**args, seed=np.array([1, 2]))


def test_unknown_method_refused_in_one_line():
    b = EchoBatch(**_args(Ofdm(8, 120e3, 8), 4, 1, 30.0), seed=1)
    with pytest.raises(ParameterError) as info:
        estimate_slot(b, method="fftw")
    assert "method='fftw'" in str(info.value) and "matmul" in str(info.value)
    assert "\n" not in str(info.value)


# --------------------------------------------------------------------------- numba path


@pytest.fixture(scope="module")
def jit():
    pytest.importorskip("rocket_fft")
    from uavisac.sensing import jit

    return jit


@pytest.mark.parametrize("plane", [False, True], ids=["line", "plane"])
def test_numba_chain_equals_the_numpy_chain(jit, plane):
    """The compiled chain's echo equals EchoBatch.block to rounding (the same normals), and
    its estimates equal the einsum path's to rounding, at high SNR and near the threshold,
    each trial the same alone or in a batch."""
    wf = Ofdm(16, 120e3, 12)
    for snr_db in (45.0, 12.0):
        args = _args(wf, 12 if plane else 16, 6, snr_db, plane, seed=int(snr_db))
        seeds = np.arange(100, 106) * 7919
        batch = EchoBatch(**args, seed=seeds)
        r = batch.block(0, wf.resource_elements)
        for t in (0, 5):
            np.testing.assert_allclose(jit.synthesize_numba(batch, t), r[t], rtol=0,
                                       atol=1e-15 * np.abs(r[t]).max())
        fast = estimate_slot(batch, method="numba")
        ref = estimate_slot(batch, method="einsum")
        for k in fast:
            np.testing.assert_allclose(fast[k], ref[k], rtol=1e-10, atol=1e-13, err_msg=k)
        for t in range(6):
            alone = estimate_slot(EchoBatch(**_one(args, t), seed=int(seeds[t])),
                                  method="numba")
            assert all(alone[k][0] == fast[k][t] for k in fast)


def test_auto_takes_the_numba_path_only_where_it_applies(jit):
    line = EchoBatch(**_args(Ofdm(16, 120e3, 12), 8, 3, 40.0), seed=np.array([1, 2, 3]))
    plane = EchoBatch(**_args(Ofdm(12, 120e3, 8), 9, 1, 40.0, plane=True), seed=5)
    for b in (line, plane):
        assert jit.applies(b)
        auto = estimate_slot(b)
        fast = estimate_slot(b, method="numba")
        assert all(np.array_equal(auto[k], fast[k]) for k in auto)
    shared = EchoBatch(**_args(Ofdm(16, 120e3, 12), 8, 3, 40.0), seed=5)  # one stream
    sc = EchoBatch(**_args(SingleCarrier(1e6, 128), 8, 1, 40.0), seed=5)
    blocks = EchoBatch(**_args(Ofdm(16, 120e3, 40), 8, 1, 40.0), seed=5)
    for b, mem in ((shared, None), (sc, None), (blocks, 150_000)):
        kw = {} if mem is None else {"memory_bytes": mem}
        assert not jit.applies(b, **kw)
        auto = estimate_slot(b, **kw)
        ref = estimate_slot(b, method="einsum", **kw)
        assert all(np.array_equal(auto[k], ref[k]) for k in auto)
    with pytest.raises(ParameterError, match="method='numba' not available"):
        estimate_slot(sc, method="numba")
    with pytest.raises(ParameterError, match="one seed per trial"):
        estimate_slot(shared, method="numba")


# ------------------------------------------------------------------ Monte Carlo, threads


def test_signal_montecarlo_sums_do_not_depend_on_the_thread_count():
    """The trials run on a thread pool; the sums are added in trial order: the same for 1
    and 2 threads, and equal to an independent accumulation of simulate's trials."""
    from uavisac.engine.montecarlo import run_montecarlo
    from uavisac.simulation.geometry import get_geometry
    from uavisac.simulation.scenario import Scenario
    from uavisac.simulation.simulator import simulate

    params = SystemParams(n_tx=8, n_rx=8, rate_threshold_bps_hz=0.0)
    sc = Scenario(slots=3, measurement_model="signal",
                  waveform={"kind": "ofdm", "subcarriers": 16,
                            "subcarrier_spacing_hz": 120e3, "symbols": 12})
    one = run_montecarlo(params, sc, trials=5, seed=9, threads=1)
    two = run_montecarlo(params, sc, trials=5, seed=9, threads=2)
    assert two.threads == 2
    np.testing.assert_array_equal(one.sums, two.sums)
    geom = get_geometry("line")
    expect = np.zeros_like(one.sums)
    for i in range(5):
        tr = simulate(params, sc, "proposed", seed=9, trial=i).trace
        for n in range(tr.shape[0]):
            geom.accumulate(expect[n], tr[n], 0.0, params.max_speed_mps)
    np.testing.assert_array_equal(two.sums, expect)
    with pytest.raises(ParameterError, match="threads=0"):
        run_montecarlo(params, sc, trials=2, seed=9, threads=0)
