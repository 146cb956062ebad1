"""CRBs of the sensing layer against finite-difference Fisher information of the synthesised
echo, the misaligned beam's gain, and the issue's quick check of the paper's constants.

The reference Fisher information is computed here from the noiseless echo of
:class:`uavisac.sensing.echo.EchoBatch` alone: central differences of the echo with respect
to every parameter (the complex amplitude's real and imaginary parts included as nuisance
parameters), F = 2/σ² Re(Dᴴ D), inverted as a whole.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavisac.params import ParameterError
from uavisac.sensing.arrays import transmit_beam, ula_steering, upa_layout
from uavisac.sensing.crb import a_constants, crb_closed_form, fisher_matrix
from uavisac.sensing.echo import EchoBatch, plan_blocks
from uavisac.sensing.waveforms import Ofdm, SingleCarrier, implied_ofdm, implied_rms

NOISE_W = 1.0


def _echo(wf, n_tx, n_rx, amp, beam, phi, tau, mu, az=None):
    b = EchoBatch(wf, n_tx, n_rx, np.array([amp]), np.asarray(beam)[None], np.array([phi]),
                  np.array([tau]), np.array([mu]), NOISE_W, 0,
                  None if az is None else np.array([az]))
    return b.noiseless()[0].ravel()


def fd_crb(wf, n_tx, n_rx, beam, phi, tau, mu, amp, az=None):
    """CRB of (φ, [θ,] τ, μ) from central differences of the synthesised echo."""
    x0 = {"phi": phi, "az": az, "tau": tau, "mu": mu}
    names = ["phi"] + (["az"] if az is not None else []) + ["tau", "mu"]
    steps = {"phi": 1e-6, "az": 1e-6, "tau": 1e-6 * wf.unambiguous_delay_s,
             "mu": 1e-6 * wf.unambiguous_doppler_hz}

    def echo(**kw):
        p = dict(x0, **kw)
        return _echo(wf, n_tx, n_rx, p.get("amp", amp), beam, p["phi"], p["tau"], p["mu"],
                     p["az"])

    cols = []
    for n in names:
        h = steps[n]
        cols.append((echo(**{n: x0[n] + h}) - echo(**{n: x0[n] - h})) / (2 * h))
    h = 1e-6 * abs(amp)
    cols.append((echo(amp=amp + h) - echo(amp=amp - h)) / (2 * h))
    cols.append((echo(amp=amp + 1j * h) - echo(amp=amp - 1j * h)) / (2 * h))
    d = np.stack(cols, 1)
    f = 2.0 / NOISE_W * (np.conj(d.T) @ d).real
    return np.diag(np.linalg.inv(f))[:len(names)]


CASES = [
    ("line-ofdm", Ofdm(8, 120e3, 6), 8, 8, None),
    ("line-sc", SingleCarrier(1e6, 64, seed=3), 6, 8, None),
    ("plane-ofdm", Ofdm(6, 60e3, 5), 9, 16, 0.3),
    ("plane-nonsquare", Ofdm(6, 60e3, 5), 8, 8, 0.0),
]


@pytest.mark.parametrize(("name", "wf", "n_tx", "n_rx", "az"), CASES, ids=[c[0] for c in CASES])
def test_fisher_against_finite_differences(name, wf, n_tx, n_rx, az):
    phi, tau, mu = 1.0, 0.37 * wf.unambiguous_delay_s, 0.11 * wf.unambiguous_doppler_hz
    amp = 0.3 * np.exp(0.7j)
    beam = transmit_beam(n_tx, phi, az)
    ref = fd_crb(wf, n_tx, n_rx, beam, phi, tau, mu, amp, az)
    got = np.diag(np.linalg.inv(fisher_matrix(wf, n_tx, n_rx, beam, phi, tau, mu,
                                              abs(amp) ** 2, az)))
    np.testing.assert_allclose(got, ref, rtol=1e-5)
    if isinstance(wf, Ofdm) and (az is None or az == 0.0 or
                                 upa_layout(n_rx)[0] == upa_layout(n_rx)[1]):
        # the aligned closed forms (exact for OFDM; the single-carrier's are nominal)
        snr = abs(amp) ** 2 * n_tx * n_rx * wf.resource_elements / NOISE_W
        cf = crb_closed_form(snr, phi, wf, n_rx, "line" if az is None else "plane")
        keys = ["elevation"] + (["azimuth"] if az is not None else []) + ["delay", "doppler"]
        np.testing.assert_allclose([float(cf[k]) for k in keys], ref, rtol=1e-5)


def test_single_carrier_nominal_closed_form_close():
    """The single-carrier's nominal a_2, a_3 (flat spectrum) against its realisation's."""
    wf = SingleCarrier(2e6, 512, seed=1)
    amp, phi = 0.1, 1.2
    ref = fd_crb(wf, 4, 4, transmit_beam(4, phi), phi, 0.4 * wf.unambiguous_delay_s,
                 1e3, amp)
    snr = amp**2 * 16 * wf.resource_elements
    a = a_constants(wf, 4)
    np.testing.assert_allclose(np.sqrt(ref[1:] * snr), [a["a2"], a["a3"]], rtol=0.1)


def test_misaligned_beam_loses_gain_as_dirichlet():
    """Echo energy |α|² |a(φ)ᴴ f|² N_r N_sym, |a(φ)ᴴ f|² from the Dirichlet kernel."""
    wf = Ofdm(4, 120e3, 3)
    n_tx, n_rx, amp = 16, 4, 0.5
    phi_pred = 1.0
    beam = transmit_beam(n_tx, phi_pred)
    for phi in (1.0, 1.02, 1.05, 1.1):
        du = math.cos(phi_pred) - math.cos(phi)
        x = math.pi * du / 2
        gain = n_tx if du == 0 else math.sin(n_tx * x) ** 2 / (n_tx * math.sin(x) ** 2)
        s = _echo(wf, n_tx, n_rx, amp, beam, phi, 1e-6, 100.0)
        energy = float(np.sum(np.abs(s) ** 2))
        assert energy == pytest.approx(amp**2 * gain * n_rx * wf.resource_elements, rel=1e-10)
        # the delay CRB (decoupled from the angle) grows by N_t / gain
        crb = np.linalg.inv(fisher_matrix(wf, n_tx, n_rx, beam, phi, 1e-6, 100.0, amp**2))
        aligned = np.linalg.inv(fisher_matrix(wf, n_tx, n_rx, transmit_beam(n_tx, phi), phi,
                                              1e-6, 100.0, amp**2))
        assert crb[1, 1] == pytest.approx(aligned[1, 1] * n_tx / gain, rel=1e-9)
    # the paper's aligned gain N_t N_r
    a = ula_steering(phi_pred, n_tx)
    assert abs(np.vdot(a, beam)) ** 2 == pytest.approx(n_tx)


def test_quick_check_of_the_paper_constants():
    """Issue 20's check: a_1 of a 32-element half-wavelength ULA ≈ 0.024 rad (paper: 1);
    a_2 = 1.2e-7 s and a_3 = 600 Hz need β ≈ 0.94 MHz and T_rms ≈ 0.19 ms, which no uniform
    OFDM grid of N_sym = 10⁴ elements has (its β T_rms ≈ 833, theirs 176)."""
    wf = Ofdm(4, 120e3, 4)
    amp, phi = 0.01, 1.1
    crb = fd_crb(wf, 32, 32, transmit_beam(32, phi), phi, 1e-6, 100.0, amp)
    snr = amp**2 * 32 * 32 * wf.resource_elements / NOISE_W
    a1 = math.sqrt(crb[0] * snr) * math.sin(phi)
    assert a1 == pytest.approx(0.0244, abs=2e-4)
    beta, trms = implied_rms(1.2e-7, 600.0)
    assert beta == pytest.approx(0.94e6, rel=0.01)
    assert trms == pytest.approx(0.19e-3, rel=0.02)
    # the OFDM grid at 120 kHz with those a_2, a_3 (rounded to integers) by FD Fisher
    g = implied_ofdm(1.2e-7, 600.0, 120e3)
    wf = Ofdm(round(g["subcarriers"]), 120e3, round(g["symbols"]))
    crb = fd_crb(wf, 1, 2, transmit_beam(1, phi), phi, 1e-6, 100.0, amp)
    snr = amp**2 * 2 * wf.resource_elements
    assert math.sqrt(crb[1] * snr) == pytest.approx(1.2e-7, rel=0.02)
    assert math.sqrt(crb[2] * snr) == pytest.approx(600.0, rel=0.02)
    assert 2000 < wf.resource_elements < 2300
    # every uniform grid of 10⁴ elements: a_2 a_3 = 1/(8π² β T) far below the paper's product
    for k, m in ((100, 100), (50, 200), (400, 25), (20, 500)):
        w = Ofdm(k, 120e3, m)
        a = a_constants(w, 1)
        assert a["a2"] * a["a3"] < 0.25 * 1.2e-7 * 600.0


def test_bad_inputs_are_refused_in_one_line():
    wf = Ofdm(8, 120e3, 4)
    with pytest.raises(ParameterError, match="doppler_hz=70000 beyond the unambiguous"):
        wf.check_target(1e-6, 7e4)
    with pytest.raises(ParameterError, match="subcarriers=0"):
        Ofdm(0, 120e3, 4)
    with pytest.raises(ParameterError, match="bandwidth_hz=-1"):
        SingleCarrier(-1.0, 10)
    with pytest.raises(ParameterError, match="memory_bytes=1000 too small"):
        plan_blocks(Ofdm(1024, 120e3, 1000), 32, 1, 1000)
    plan = plan_blocks(Ofdm(64, 120e3, 200), 32, 10, 4 * 2**20)
    assert plan.n_blocks > 1 and plan.block_len % 64 == 0
