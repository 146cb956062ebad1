"""Estimators of one slot: ML angle(s), then the delay–Doppler matched filter.

As in the paper (Sec. II-C): the angle by maximum likelihood over the receive array, then
delay and Doppler by matched filtering.

* Angle: first without the waveform (deterministic single-source model): the direction
  maximising b(u)ᴴ C b(u), C = R Rᴴ the sample covariance, over direction cosines u = cos φ
  (line) or (u_x, u_y) = cos φ (cos θ, sin θ) (plane): a coarse grid at a quarter of the
  beamwidth (0.5/N_r in u), then Newton steps on the exact criterion (clipped to the grid
  step), so no grid floor. After delay and Doppler, the same ML on the matched filter's
  spatial signature v = R w(τ̂, μ̂)* (the known-waveform ML; the covariance step alone loses
  a factor 1 + N_sym/SNR in variance when each element's SNR is low).
* Delay–Doppler: the receive beam b(φ̂) forms y = b(φ̂)ᴴ R / N_r; the ML (τ, μ) maximises
  |w(τ, μ)ᴴ y|² (the 2-D matched filter). Coarse: the 2-D periodogram (OFDM: an IFFT over
  subcarriers and an FFT over symbols, both zero-padded 2×; Braun, Sturm, Jondral 2010) or,
  single-carrier, a frequency-domain correlation per Doppler bin (2× in delay, 1/(2T) in
  Doppler over ±``max_doppler_hz``); then Newton steps with analytic derivatives.

Everything is batched over trials (NumPy FFTs); :func:`estimate_slot` runs the whole chain
over an :class:`~uavisac.sensing.echo.EchoBatch`, block by block.
"""

from __future__ import annotations

import math

import numpy as np

from uavisac.params import ParameterError
from uavisac.sensing.arrays import ula_positions, upa_layout, upa_positions
from uavisac.sensing.echo import DEFAULT_MEMORY_BYTES, EchoBatch, plan_blocks
from uavisac.sensing.waveforms import Ofdm, SingleCarrier, Waveform

#: Newton steps of each refinement.
NEWTON_STEPS = 12
#: How :func:`estimate_slot` computes: ``"auto"`` (default: ``"numba"`` where it applies and
#: ``rocket-fft`` is installed, else ``"einsum"``; docs/sensing.md "Speed" has the
#: measurements), ``"einsum"`` (the chain with ``numpy.einsum``, the code before the
#: speed-up), ``"matmul"`` (the same chain with the contractions — R Rᴴ, the grid search, the
#: beamforming, the matched filter's sums — as batched matrix products, BLAS: faster with
#: one BLAS thread, slower when OpenBLAS's threads compete for a loaded machine's cores) or
#: ``"numba"`` (:mod:`uavisac.sensing.jit`, one compiled chain per trial: the line, OFDM, one
#: block, one seed per trial).
METHODS = ("auto", "matmul", "einsum", "numba")


class _Einsum:
    """The chain's contractions with ``numpy.einsum`` (the reference)."""

    @staticmethod
    def gram(r):  # R Rᴴ per trial, (T, N, L) -> (T, N, N)
        return np.einsum("tin,tjn->tij", r, np.conj(r))

    @staticmethod
    def grid_power(bg, cov):  # bᴴ C b per grid point, (G, N), (T, N, N) -> (T, G)
        return np.einsum("gi,tij,gj->tg", np.conj(bg), cov, bg).real

    @staticmethod
    def matvec(a, x):  # (T, M, N), (T, N) -> (T, M)
        return np.einsum("tij,tj->ti", a, x)

    @staticmethod
    def quad(v1, cov, v2):  # v1ᴴ C v2, -> (T,)
        return np.einsum("ti,tij,tj->t", np.conj(v1), cov, v2)

    @staticmethod
    def beamform(beam, r):  # bᴴ R per trial, (T, N), (T, N, L) -> (T, L)
        return np.einsum("ti,tin->tn", np.conj(beam), r)


class _Matmul:
    """The same contractions as batched matrix products (BLAS): each trial's numbers are
    computed by the same calls whatever the batch it is in."""

    @staticmethod
    def gram(r):
        return r @ np.conj(r).transpose(0, 2, 1)

    @staticmethod
    def grid_power(bg, cov):
        return np.sum((np.conj(bg) @ cov) * bg, -1).real

    @staticmethod
    def matvec(a, x):
        return (a @ x[:, :, None])[:, :, 0]

    @staticmethod
    def quad(v1, cov, v2):
        return np.sum(np.conj(v1) * (cov @ v2[:, :, None])[:, :, 0], -1)

    @staticmethod
    def beamform(beam, r):
        return (np.conj(beam)[:, None, :] @ r)[:, 0, :]


_OPS = {"matmul": _Matmul, "einsum": _Einsum}


def _ops(method: str):
    if method not in _OPS:
        raise ParameterError(f"parameter method={method!r} unknown here; allowed: "
                             f"{', '.join(_OPS)}")
    return _OPS[method]


def _newton_1d(fun, x0, step_max):
    """Maximise per trial with Newton steps clipped to ±step_max; fun(x) -> (J, J', J'')."""
    x = x0.copy()
    for _ in range(NEWTON_STEPS):
        _, d1, d2 = fun(x)
        newton = -d1 / np.where(d2 < 0, d2, -np.inf)
        step = np.where(d2 < 0, newton, np.sign(d1) * step_max)
        x = x + np.clip(step, -step_max, step_max)
    return x


def _newton_2d(fun, x0, step_max):
    """Maximise per trial in 2-D; fun(x) -> (J, grad (T, 2), hess (T, 2, 2)).

    Newton steps with the Hessian shifted to be negative definite where it is not
    (Levenberg–Marquardt), each clipped to ±step_max per coordinate.
    """
    x = x0.copy()
    for _ in range(NEWTON_STEPS):
        _, g, h = fun(x)
        a, b, d = h[:, 0, 0], 0.5 * (h[:, 0, 1] + h[:, 1, 0]), h[:, 1, 1]
        half_tr, disc = 0.5 * (a + d), np.sqrt(0.25 * (a - d) ** 2 + b * b)
        lam_max, lam_min = half_tr + disc, half_tr - disc
        shift = np.where(lam_max < 0, 0.0, lam_max + 0.5 * np.abs(lam_min) + 1e-300)
        a, d = a - shift, d - shift
        det = a * d - b * b
        sx = -(d * g[:, 0] - b * g[:, 1]) / det
        sy = -(-b * g[:, 0] + a * g[:, 1]) / det
        step = np.stack([sx, sy], -1)
        x = x + np.clip(np.nan_to_num(step), -step_max, step_max)
    return x


def angle_ml_line(cov: np.ndarray, n_rx: int, method: str = "einsum") -> np.ndarray:
    """ML elevation from the sample covariance of the line's ULA.

    Parameters
    ----------
    cov : numpy.ndarray
        C = R Rᴴ per trial, shape (T, N_r, N_r).
    n_rx : int
        N_r.
    method : str
        ``"einsum"`` (default) or ``"matmul"`` (:data:`METHODS`).

    Returns
    -------
    numpy.ndarray
        φ̂ in [0, π], rad, shape (T,).
    """
    ops = _ops(method)
    p = ula_positions(n_rx)
    h = 0.5 / n_rx
    grid = np.arange(-1.0 + h / 2, 1.0, h)
    bg = np.exp(1j * np.pi * p[None, :] * grid[:, None])                # (G, N)
    power = ops.grid_power(bg, cov)
    u0 = grid[np.argmax(power, axis=1)]

    def fun(u):
        b = np.exp(1j * np.pi * p[None, :] * u[:, None])
        db = 1j * np.pi * p * b
        d2b = (1j * np.pi * p) ** 2 * b
        cb = ops.matvec(cov, b)
        j0 = np.sum(np.conj(b) * cb, -1).real
        j1 = 2.0 * np.sum(np.conj(db) * cb, -1).real
        j2 = 2.0 * (np.sum(np.conj(d2b) * cb, -1).real + ops.quad(db, cov, db).real)
        return j0, j1, j2

    u = np.clip(_newton_1d(fun, u0, h), -1.0, 1.0)
    return np.arccos(u)


def angle_ml_plane(cov: np.ndarray, n_rx: int,
                   method: str = "einsum") -> tuple[np.ndarray, np.ndarray]:
    """ML elevation and azimuth from the sample covariance of the plane's UPA (``cov``,
    ``n_rx`` and ``method`` as in :func:`angle_ml_line`).

    Returns
    -------
    elevation_rad, azimuth_rad : numpy.ndarray
        φ̂ in [0, π/2] and θ̂ in (−π, π], rad, shape (T,).
    """
    ops = _ops(method)
    mx, my = upa_layout(n_rx)
    px, py = upa_positions(n_rx)
    hx, hy = 0.5 / mx, 0.5 / my
    gx = np.arange(-1.0 + hx / 2, 1.0, hx)
    gy = np.arange(-1.0 + hy / 2, 1.0, hy)
    ux, uy = np.meshgrid(gx, gy, indexing="ij")
    keep = ux**2 + uy**2 < 1.0
    ux, uy = ux[keep], uy[keep]
    bg = np.exp(1j * np.pi * (px[None, :] * ux[:, None] + py[None, :] * uy[:, None]))
    power = ops.grid_power(bg, cov)
    best = np.argmax(power, axis=1)
    x0 = np.stack([ux[best], uy[best]], -1)
    scale = np.array([hx, hy])

    def fun(z):
        u = z * scale
        b = np.exp(1j * np.pi * (px * u[:, :1] + py * u[:, 1:]))
        dx = 1j * np.pi * px * hx
        dy = 1j * np.pi * py * hy
        cb = ops.matvec(cov, b)
        j0 = np.sum(np.conj(b) * cb, -1).real
        g = np.stack([2 * np.sum(np.conj(dx * b) * cb, -1).real,
                      2 * np.sum(np.conj(dy * b) * cb, -1).real], -1)
        hxx = 2 * (np.sum(np.conj(dx * dx * b) * cb, -1).real + ops.quad(dx * b, cov, dx * b).real)
        hyy = 2 * (np.sum(np.conj(dy * dy * b) * cb, -1).real + ops.quad(dy * b, cov, dy * b).real)
        hxy = 2 * (np.sum(np.conj(dx * dy * b) * cb, -1).real + ops.quad(dx * b, cov, dy * b).real)
        return j0, g, np.stack([np.stack([hxx, hxy], -1), np.stack([hxy, hyy], -1)], -2)

    z = _newton_2d(fun, x0 / scale, 0.5) * scale
    rho = np.clip(np.hypot(z[:, 0], z[:, 1]), 0.0, 1.0)
    return np.arccos(rho), np.arctan2(z[:, 1], z[:, 0])


def _ofdm_terms(y, wf: Ofdm, tau, mu, ops=_Einsum):
    """A_pq = Σ y (j2πf)^p (−j2πt)^q e^{j2π f τ} e^{−j2π t μ} for p + q ≤ 2."""
    f = wf.frequencies_hz()
    t = wf.times_s()
    ef = np.exp(2j * np.pi * f * tau[:, None])
    et = np.exp(-2j * np.pi * t * mu[:, None])
    kf = 2j * np.pi * f
    kt = -2j * np.pi * t
    z = [ops.matvec(y, ef * kf**p) for p in range(3)]
    return {(p, q): np.sum(z[p] * et * kt**q, -1) for p in range(3) for q in range(3 - p)}


def _sc_terms(y, wf: SingleCarrier, spec_conj, tau, mu):
    f = wf.frequencies_hz()
    t = wf.times_s()
    x = y * np.exp(-2j * np.pi * t * mu[:, None])
    kt = -2j * np.pi * t
    xs = [np.fft.fft(x * kt**q, axis=-1) * spec_conj for q in range(3)]
    ef = np.exp(2j * np.pi * f * tau[:, None]) / wf.symbols
    kf = 2j * np.pi * f
    return {(p, q): np.sum(xs[q] * ef * kf**p, -1) for p in range(3) for q in range(3 - p)}


def _refine(terms, tau0, mu0, h_tau, h_mu):
    scale = np.array([h_tau, h_mu])

    def fun(z):
        a = terms(z[:, 0] * h_tau, z[:, 1] * h_mu)
        a0 = a[(0, 0)]
        d = [a[(1, 0)] * h_tau, a[(0, 1)] * h_mu]
        dd = [[a[(2, 0)] * h_tau**2, a[(1, 1)] * h_tau * h_mu],
              [a[(1, 1)] * h_tau * h_mu, a[(0, 2)] * h_mu**2]]
        g = np.stack([2 * (np.conj(a0) * d[i]).real for i in range(2)], -1)
        h = np.stack([np.stack([2 * (np.conj(d[i]) * d[j] + np.conj(a0) * dd[i][j]).real
                                for j in range(2)], -1) for i in range(2)], -2)
        return np.abs(a0) ** 2, g, h

    z0 = np.stack([tau0 / h_tau, mu0 / h_mu], -1)
    z = _newton_2d(fun, z0, 0.5) * scale
    return z[:, 0], z[:, 1]


def delay_doppler_ml(y: np.ndarray, waveform: Waveform, max_doppler_hz: float | None = None,
                     memory_bytes: int = DEFAULT_MEMORY_BYTES, method: str = "einsum"):
    """ML delay and Doppler from the beamformed record y (the 2-D matched filter).

    Parameters
    ----------
    y : numpy.ndarray
        Shape (T, N_sym): the beamformed slot.
    waveform : Waveform
    max_doppler_hz : float, optional
        Single-carrier: the Doppler search range ±max_doppler_hz (default: the unambiguous
        range). OFDM searches its whole unambiguous range.
    memory_bytes : int
        Budget of the single-carrier search's work arrays, bytes.
    method : str
        ``"einsum"`` (default) or ``"matmul"`` (:data:`METHODS`).

    Returns
    -------
    delay_s, doppler_hz : numpy.ndarray
        Shape (T,); the delay in [0, unambiguous delay) up to the refinement's last step.
    """
    trials = y.shape[0]
    ops = _ops(method)
    if isinstance(waveform, Ofdm):
        k, m = waveform.subcarriers, waveform.symbols
        pk, pm = 2 * k, 2 * m
        grid = y.reshape(trials, m, k)
        spec = np.fft.fft(np.fft.ifft(grid, n=pk, axis=2), n=pm, axis=1)
        best = np.argmax(np.abs(spec.reshape(trials, -1)), axis=1)
        jm, ik = np.unravel_index(best, (pm, pk))
        tau0 = ik / (pk * waveform.subcarrier_spacing_hz)
        mu0 = np.fft.fftfreq(pm, waveform.symbol_s)[jm]
        h_tau = 1.0 / (pk * waveform.subcarrier_spacing_hz)
        h_mu = waveform.subcarrier_spacing_hz / pm
        return _refine(lambda a, b: _ofdm_terms(grid, waveform, a, b, ops), tau0, mu0, h_tau, h_mu)
    if not isinstance(waveform, SingleCarrier):
        raise ParameterError(f"parameter waveform={waveform!r} unknown; allowed: Ofdm, "
                             "SingleCarrier")
    n = waveform.symbols
    lim = waveform.unambiguous_doppler_hz
    span = lim if max_doppler_hz is None else float(max_doppler_hz)
    if not (math.isfinite(span) and 0 < span <= lim):
        raise ParameterError(f"parameter max_doppler_hz={max_doppler_hz!r} out of range; "
                             f"allowed: (0, {lim:g}] Hz (the unambiguous range)")
    duration = n / waveform.bandwidth_hz
    h_mu = 0.5 / duration
    mus = np.arange(-span, span + h_mu / 2, h_mu)
    h_tau = 0.5 / waveform.bandwidth_hz
    spec_conj = np.conj(waveform.spectrum())
    kidx = np.round(waveform.frequencies_hz() * n / waveform.bandwidth_hz).astype(int) % (2 * n)
    t = waveform.times_s()
    best_val = np.full(trials, -1.0)
    tau0 = np.zeros(trials)
    mu0 = np.zeros(trials)
    chunk = max(1, int(memory_bytes // (16 * 4 * n * max(trials, 1))))
    for lo in range(0, len(mus), chunk):
        mc = mus[lo:lo + chunk]
        x = y[:, None, :] * np.exp(-2j * np.pi * t * mc[:, None])[None]
        z = np.fft.fft(x, axis=-1) * spec_conj
        pad = np.zeros(z.shape[:-1] + (2 * n,), dtype=complex)
        pad[..., kidx] = z
        a = np.abs(np.fft.ifft(pad, axis=-1))
        flat = a.reshape(trials, -1)
        arg = np.argmax(flat, axis=1)
        val = flat[np.arange(trials), arg]
        jm, it = np.unravel_index(arg, a.shape[1:])
        better = val > best_val
        best_val = np.where(better, val, best_val)
        tau0 = np.where(better, it * h_tau, tau0)
        mu0 = np.where(better, mc[jm], mu0)
    return _refine(lambda a, b: _sc_terms(y, waveform, spec_conj, a, b), tau0, mu0, h_tau,
                   h_mu)


def estimate_slot(batch: EchoBatch, max_doppler_hz: float | None = None,
                  memory_bytes: int = DEFAULT_MEMORY_BYTES, method: str = "auto") -> dict:
    """Synthesise and estimate the echoes of ``batch``: angle(s), delay and Doppler.

    Pass 1 accumulates the sample covariance block by block; its ML angle gives the receive
    beam; pass 2 regenerates each block (same seeds) and beamforms it; the matched filter
    estimates delay and Doppler; pass 3 correlates each antenna with w(τ̂, μ̂) and the ML
    angle of that spatial signature is the estimate. One block (synthesised once) when the
    echo fits in ``memory_bytes``.

    Parameters
    ----------
    batch : EchoBatch
        The trials of the slot; with one seed per trial (``batch.seed`` an array) every
        trial's estimates are those of the trial alone, bit for bit, whatever the batch.
    max_doppler_hz : float, optional
        Single-carrier Doppler search range, Hz (:func:`delay_doppler_ml`).
    memory_bytes : int
        Memory budget of the slot's processing, bytes.
    method : str
        :data:`METHODS`: ``"auto"`` (default: ``"numba"`` where
        :func:`uavisac.sensing.jit.applies`, else ``"einsum"``), ``"einsum"`` (the code
        before; the others equal it to rounding), ``"matmul"`` (BLAS contractions) or
        ``"numba"`` (:func:`uavisac.sensing.jit.estimate_slot_numba`).

    Returns
    -------
    dict
        ``elevation`` (rad), ``delay`` (s), ``doppler`` (Hz) and, in the plane,
        ``azimuth`` (rad), each shape (T,).

    Raises
    ------
    ParameterError
        If the echo does not fit (:func:`~uavisac.sensing.echo.plan_blocks`), or for an
        unknown ``method``.
    """
    if method in ("auto", "numba"):
        from uavisac.sensing import jit

        if method == "numba" or jit.applies(batch, memory_bytes):
            return jit.estimate_slot_numba(batch, memory_bytes)
        method = "einsum"
    if method not in _OPS:
        raise ParameterError(f"parameter method={method!r} unknown; allowed: "
                             f"{', '.join(METHODS)}")
    ops = _OPS[method]
    wf = batch.waveform
    plan = plan_blocks(wf, batch.n_rx, batch.trials, memory_bytes)
    if plan.trials_per_batch < batch.trials:
        raise ParameterError(f"parameter trials={batch.trials} too many for one batch; "
                             f"allowed: at most {plan.trials_per_batch} with memory_bytes="
                             f"{memory_bytes}")
    cov = np.zeros((batch.trials, batch.n_rx, batch.n_rx), dtype=complex)
    blocks = [batch.block(i, plan.block_len) for i in range(plan.n_blocks)] \
        if plan.n_blocks == 1 else None
    for i in range(plan.n_blocks):
        r = blocks[i] if blocks is not None else batch.block(i, plan.block_len)
        cov += ops.gram(r)
    out = _angles(cov, batch, method)
    y = np.empty((batch.trials, wf.resource_elements), dtype=complex)
    for i in range(plan.n_blocks):
        r = blocks[i] if blocks is not None else batch.block(i, plan.block_len)
        lo = i * plan.block_len
        y[:, lo:lo + r.shape[2]] = ops.beamform(out["beam"], r) / batch.n_rx
    out["delay"], out["doppler"] = delay_doppler_ml(y, wf, max_doppler_hz, memory_bytes,
                                                    method)
    # pass 3: the spatial signature v = R w(τ̂, μ̂)* / N_sym, then the angle(s) again by ML
    # on |b(u)ᴴ v|² (the known-waveform ML, efficient whatever the per-element SNR)
    w = wf.template(out["delay"], out["doppler"])
    v = np.zeros((batch.trials, batch.n_rx), dtype=complex)
    for i in range(plan.n_blocks):
        r = blocks[i] if blocks is not None else batch.block(i, plan.block_len)
        lo = i * plan.block_len
        v += ops.matvec(r, np.conj(w[:, lo:lo + r.shape[2]]))
    out.update(_angles(v[:, :, None] * np.conj(v[:, None, :]), batch, method))
    del out["beam"]
    return out


def _angles(cov, batch: EchoBatch, method: str) -> dict:
    out = {}
    if batch.azimuth_rad is None:
        out["elevation"] = angle_ml_line(cov, batch.n_rx, method)
        out["beam"] = np.exp(1j * np.pi * ula_positions(batch.n_rx)
                             * np.cos(out["elevation"])[:, None])
    else:
        out["elevation"], out["azimuth"] = angle_ml_plane(cov, batch.n_rx, method)
        px, py = upa_positions(batch.n_rx)
        u = np.cos(out["elevation"])[:, None]
        out["beam"] = np.exp(1j * np.pi * u * (px * np.cos(out["azimuth"])[:, None]
                                               + py * np.sin(out["azimuth"])[:, None]))
    return out
