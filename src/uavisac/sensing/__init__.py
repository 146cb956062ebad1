"""Signal-level sensing (issue 20): the echo under the paper's measurement abstraction.

The paper's eq. ``measuresigma`` models each slot's radar measurement as Gaussian with
CRB-shaped variances scaled by constants a_1..a_3 (a_4 for the plane's azimuth). This package
simulates what lies under it:

* :mod:`~uavisac.sensing.arrays` — the paper's ULA steering vectors a(φ), b(φ) (line) and a
  uniform planar array (plane), the transmit beam f steered at a predicted direction;
* :mod:`~uavisac.sensing.waveforms` — OFDM and single-carrier waveforms, normalised to the
  paper's per-slot energy and SNR;
* :mod:`~uavisac.sensing.echo` — echo synthesis (delay, Doppler, channel phase, AWGN), its
  memory estimated first, long echoes in blocks;
* :mod:`~uavisac.sensing.estimators` — ML angle(s) and the delay–Doppler matched filter,
  each a coarse grid then Newton refinement (no grid floor);
* :mod:`~uavisac.sensing.jit` — the same chain compiled by numba (rocket-fft's FFTs), the
  default for OFDM echoes;
* :mod:`~uavisac.sensing.crb` — the closed-form CRBs, hence the waveform's a_1..a_4;
* :mod:`~uavisac.sensing.calibration` — Monte Carlo of the estimators over SNR (the
  ``uavisac calibrate`` command and the ``calibration`` figure).

It imports only :mod:`uavisac.params` (a layer beside :mod:`uavisac.design`).
"""
