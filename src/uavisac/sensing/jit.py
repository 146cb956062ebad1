"""One slot's echo processing compiled by numba, trial by trial (the ``"numba"`` method).

The chain of :func:`uavisac.sensing.estimators.estimate_slot` for an OFDM waveform whose
echo is one block (:func:`uavisac.sensing.echo.plan_blocks`), on the line's ULA or the
plane's UPA, written as loops and compiled once (``cache=True``, ``nogil=True``: trials on
several threads run in parallel):

1. the echo R = α c ⊗ w + Z of each trial, its noise drawn inside the compiled code from
   the trial's own generator (PCG64(SeedSequence([seed, 0])), numba's ``Generator``, the
   same normals as NumPy's): R equals :meth:`~uavisac.sensing.echo.EchoBatch.block` to
   rounding (NumPy's complex products round differently), stored as real and imaginary
   planes of shape (N_r, N_sym);
2. C = R Rᴴ (outer products over the resource elements, vectorised over antennas; no
   BLAS, so no threads), the ML direction on the quarter-beamwidth grid (elevation; in the
   plane (u_x, u_y)) and 12 Newton steps;
3. the receive beam, the beamformed record y, the 2-D periodogram by rocket-fft's numba
   FFTs (``numpy.fft`` inside compiled code), the Newton refinement of (τ, μ);
4. the spatial signature v = R w(τ̂, μ̂)* and the ML direction again.

The arithmetic is that of the NumPy chain, the sums in another order: the estimates equal
the ``"matmul"`` and ``"einsum"`` methods' to rounding (a few 1e-16 relative; tested). A
trial's estimates depend only on its own inputs and seed, so they are the same whatever
the batch. Needs ``rocket-fft`` (the ``fast`` extra), imported on first use.
"""

from __future__ import annotations

import functools
import math

import numba
import numpy as np

from uavisac.params import ParameterError
from uavisac.sensing.arrays import ula_positions, upa_layout, upa_positions
from uavisac.sensing.echo import DEFAULT_MEMORY_BYTES, EchoBatch, block_generator, plan_blocks
from uavisac.sensing.waveforms import Ofdm

#: Newton steps of each refinement (as :data:`uavisac.sensing.estimators.NEWTON_STEPS`).
NEWTON_STEPS = 12


@functools.cache
def available() -> bool:
    """Whether the numba path can run (``rocket-fft`` importable)."""
    try:
        import rocket_fft  # noqa: F401
    except ImportError:
        return False
    return True


def supports(batch: EchoBatch, memory_bytes: int = DEFAULT_MEMORY_BYTES) -> bool:
    """Whether :func:`estimate_slot_numba` handles ``batch``: an OFDM waveform (line or
    plane), each trial's echo one block within ``memory_bytes``."""
    if not isinstance(batch.waveform, Ofdm):
        return False
    return plan_blocks(batch.waveform, batch.n_rx, 1, memory_bytes).n_blocks == 1


def applies(batch: EchoBatch, memory_bytes: int = DEFAULT_MEMORY_BYTES) -> bool:
    """Whether ``method="auto"`` takes the numba path for ``batch``: :func:`supports` it,
    one seed per trial (or one trial) and ``rocket-fft`` installed."""
    return (supports(batch, memory_bytes) and np.size(batch.seed) == batch.trials
            and available())


def estimate_slot_numba(batch: EchoBatch, memory_bytes: int = DEFAULT_MEMORY_BYTES) -> dict:
    """:func:`uavisac.sensing.estimators.estimate_slot` compiled, one trial after another.

    Parameters
    ----------
    batch : EchoBatch
        OFDM waveform, line (ULA) or plane (UPA, ``batch.azimuth_rad`` given);
        ``batch.seed`` an int (a batch of one trial) or one int per trial.
    memory_bytes : int
        Memory budget of one trial's echo, bytes.

    Returns
    -------
    dict
        ``elevation`` (rad), ``delay`` (s), ``doppler`` (Hz) and, in the plane,
        ``azimuth`` (rad), each shape (T,).

    Raises
    ------
    ParameterError
        For a batch it does not handle (:func:`supports`), a batch of several trials with
        one seed, or without ``rocket-fft``.
    """
    if not supports(batch, memory_bytes):
        raise ParameterError("parameter method='numba' not available for this echo; allowed: "
                             "an OFDM waveform, an echo of one block (else method='einsum' or "
                             "'matmul')")
    seeds = np.atleast_1d(np.asarray(batch.seed))
    if len(seeds) != batch.trials:
        raise ParameterError(f"parameter seed={batch.seed!r} is one stream for "
                             f"{batch.trials} trials; allowed with method='numba': one seed "
                             "per trial (or one trial)")
    if not available():
        raise ParameterError("parameter method='numba' needs the package rocket-fft; "
                             "allowed: pip install 'uavisac[fast]', or method='matmul'")
    wf = batch.waveform
    c_all = batch.array_response() * batch.amplitude[:, None]
    w_all = batch.template()
    scale = math.sqrt(batch.noise_w / 2.0)
    plane = batch.azimuth_rad is not None
    keys = ("elevation", "azimuth", "delay", "doppler") if plane else \
        ("elevation", "delay", "doppler")
    out = {key: np.empty(batch.trials) for key in keys}
    geometry = _plane_grid(batch.n_rx) if plane else _line_grid(batch.n_rx)
    kernel = _kernel(plane)
    for t in range(batch.trials):
        res = kernel(block_generator(int(seeds[t]), 0), c_all[t], w_all[t], scale, *geometry,
                     wf.subcarriers, wf.symbols, wf.subcarrier_spacing_hz, wf.frequencies_hz(),
                     wf.times_s())
        for key, val in zip(keys, res, strict=True):
            out[key][t] = val
    return out


def _line_grid(n_rx):
    """The ULA's positions and coarse grid of direction cosines (as
    ``estimators.angle_ml_line``)."""
    h = 0.5 / n_rx
    return ula_positions(n_rx), np.arange(-1.0 + h / 2, 1.0, h)


def _plane_grid(n_rx):
    """The UPA's positions, its coarse grid in (u_x, u_y) and the grid steps (as
    ``estimators.angle_ml_plane``)."""
    mx, my = upa_layout(n_rx)
    px, py = upa_positions(n_rx)
    hx, hy = 0.5 / mx, 0.5 / my
    gx = np.arange(-1.0 + hx / 2, 1.0, hx)
    gy = np.arange(-1.0 + hy / 2, 1.0, hy)
    ux, uy = np.meshgrid(gx, gy, indexing="ij")
    keep = ux**2 + uy**2 < 1.0
    return px, py, ux[keep], uy[keep], hx, hy


def synthesize_numba(batch: EchoBatch, trial: int) -> np.ndarray:
    """The echo of trial ``trial`` as the compiled chain synthesises it, shape (N_r, N_sym)
    (for tests: equals ``batch.block(0, N_sym)[trial]`` with per-trial seeds)."""
    seeds = np.atleast_1d(np.asarray(batch.seed))
    c = batch.array_response()[trial] * batch.amplitude[trial]
    re, im = _synth(block_generator(int(seeds[trial]), 0), c, batch.template()[trial],
                    math.sqrt(batch.noise_w / 2.0))
    return re + 1j * im


_JIT = dict(cache=True, error_model="numpy", nogil=True)


@numba.njit(**_JIT)
def _synth(rng, c, w, scale):
    """R = (a + jb) s + c wᵀ with a, b the generator's normals in the order
    :meth:`~uavisac.sensing.echo.EchoBatch.block` draws them (all real parts, then all
    imaginary parts, antenna by antenna); planes of shape (N, L)."""
    n = c.shape[0]
    ln = w.shape[0]
    re = np.empty((n, ln))
    im = np.empty((n, ln))
    for i in range(n):
        cr, ci = c[i].real, c[i].imag
        for k in range(ln):
            re[i, k] = rng.standard_normal() * scale + (cr * w[k].real - ci * w[k].imag)
    for i in range(n):
        cr, ci = c[i].real, c[i].imag
        for k in range(ln):
            im[i, k] = rng.standard_normal() * scale + (cr * w[k].imag + ci * w[k].real)
    return re, im


#: Resource elements per block of :func:`_gram`'s transposition (fits in L1 with N ≤ 64).
GRAM_BLOCK = 64


@numba.njit(**_JIT)
def _gram(re, im):
    """C = R Rᴴ from the planes (N, L), shape (N, N): outer products accumulated over the
    resource elements, GRAM_BLOCK at a time through a small transposed copy (the inner loop
    over all N columns vectorises)."""
    n, ln = re.shape
    cr = np.zeros((n, n))
    ci = np.zeros((n, n))
    tr = np.empty((GRAM_BLOCK, n))
    ti = np.empty((GRAM_BLOCK, n))
    for k0 in range(0, ln, GRAM_BLOCK):
        nb = min(GRAM_BLOCK, ln - k0)
        for i in range(n):
            for q in range(nb):
                tr[q, i] = re[i, k0 + q]
                ti[q, i] = im[i, k0 + q]
        for q in range(nb):
            for i in range(n):
                a = tr[q, i]
                b = ti[q, i]
                for j in range(n):
                    cr[i, j] += a * tr[q, j] + b * ti[q, j]
                    ci[i, j] += b * tr[q, j] - a * ti[q, j]
    cov = np.empty((n, n), dtype=np.complex128)
    for i in range(n):
        for j in range(n):
            cov[i, j] = complex(cr[i, j], ci[i, j])
    return cov


@numba.njit(**_JIT)
def _quad(cov, b, n):
    """Re bᴴ C b of the ML angle searches (the sample covariance C, the steering vector b)."""
    val = 0.0
    for i in range(n):
        s = 0j
        for j in range(n):
            s += cov[i, j] * b[j]
        val += (np.conj(b[i]) * s).real
    return val


@numba.njit(**_JIT)
def _angle_line(cov, p, grid):
    """ML elevation from C (the grid of direction cosines, then Newton), as
    ``estimators.angle_ml_line``."""
    n = p.shape[0]
    h = 0.5 / n
    best = -np.inf
    u0 = 0.0
    b = np.empty(n, dtype=np.complex128)
    for g in range(grid.shape[0]):
        u = grid[g]
        for i in range(n):
            b[i] = np.exp(1j * np.pi * p[i] * u)
        val = _quad(cov, b, n)
        if val > best:
            best = val
            u0 = u
    u = u0
    db = np.empty(n, dtype=np.complex128)
    for _ in range(NEWTON_STEPS):
        for i in range(n):
            b[i] = np.exp(1j * np.pi * p[i] * u)
            db[i] = 1j * np.pi * p[i] * b[i]
        j1 = 0.0
        j2 = 0.0
        for i in range(n):
            cb = 0j
            cdb = 0j
            for j in range(n):
                cb += cov[i, j] * b[j]
                cdb += cov[i, j] * db[j]
            d2b = (1j * np.pi * p[i]) ** 2 * b[i]
            j1 += (np.conj(db[i]) * cb).real
            j2 += (np.conj(d2b) * cb).real + (np.conj(db[i]) * cdb).real
        j1 *= 2.0
        j2 *= 2.0
        step = -j1 / j2 if j2 < 0 else math.copysign(h, j1) if j1 != 0 else 0.0
        u += min(max(step, -h), h)
    return math.acos(min(max(u, -1.0), 1.0))


@numba.njit(**_JIT)
def _newton_2d_step(g0, g1, h00, h01, h11):
    """One Levenberg–Marquardt-safeguarded Newton step in 2-D, each coordinate clipped to
    ±0.5 (as ``estimators._newton_2d``)."""
    a, b, d = h00, h01, h11
    half_tr = 0.5 * (a + d)
    disc = math.sqrt(0.25 * (a - d) ** 2 + b * b)
    lam_max, lam_min = half_tr + disc, half_tr - disc
    shift = 0.0 if lam_max < 0 else lam_max + 0.5 * abs(lam_min) + 1e-300
    a -= shift
    d -= shift
    det = a * d - b * b
    sx = -(d * g0 - b * g1) / det
    sy = -(-b * g0 + a * g1) / det
    if math.isnan(sx):
        sx = 0.0
    if math.isnan(sy):
        sy = 0.0
    return min(max(sx, -0.5), 0.5), min(max(sy, -0.5), 0.5)


@numba.njit(**_JIT)
def _delay_doppler_ofdm(y, k, m, spacing_hz, f, t):
    """ML (τ, μ) of the beamformed record y (symbol-major, N_sym = m k): the zero-padded
    periodogram by FFTs, then Newton steps on |A_00|² (as ``estimators._refine``)."""
    grid = y.reshape((m, k))
    spec = np.fft.fft(np.fft.ifft(grid, n=2 * k, axis=1), n=2 * m, axis=0)
    pm, pk = 2 * m, 2 * k
    best = -1.0
    jm = 0
    ik = 0
    for a in range(pm):
        for b in range(pk):
            v = abs(spec[a, b])
            if v > best:
                best = v
                jm = a
                ik = b
    symbol_s = 1.0 / spacing_hz
    tau0 = ik / (pk * spacing_hz)
    val = 1.0 / (pm * symbol_s)
    mu0 = (jm if jm < (pm + 1) // 2 else jm - pm) * val
    h_tau = 1.0 / (pk * spacing_hz)
    h_mu = spacing_hz / pm
    z0 = tau0 / h_tau
    z1 = mu0 / h_mu
    zp = np.empty((3, m), dtype=np.complex128)
    for _ in range(NEWTON_STEPS):
        tau = z0 * h_tau
        mu = z1 * h_mu
        zp[:, :] = 0
        for kk in range(k):
            ef = np.exp(2j * np.pi * f[kk] * tau)
            kf = 2j * np.pi * f[kk]
            for mm in range(m):
                x = grid[mm, kk] * ef
                zp[0, mm] += x
                zp[1, mm] += x * kf
                zp[2, mm] += x * kf * kf
        a00 = 0j
        a10 = 0j
        a20 = 0j
        a01 = 0j
        a11 = 0j
        a02 = 0j
        for mm in range(m):
            et = np.exp(-2j * np.pi * t[mm] * mu)
            kt = -2j * np.pi * t[mm]
            a00 += zp[0, mm] * et
            a10 += zp[1, mm] * et
            a20 += zp[2, mm] * et
            a01 += zp[0, mm] * et * kt
            a11 += zp[1, mm] * et * kt
            a02 += zp[0, mm] * et * kt * kt
        d0 = a10 * h_tau
        d1 = a01 * h_mu
        g0 = 2 * (np.conj(a00) * d0).real
        g1 = 2 * (np.conj(a00) * d1).real
        h00 = 2 * (np.conj(d0) * d0 + np.conj(a00) * a20 * h_tau**2).real
        h01 = 2 * (np.conj(d0) * d1 + np.conj(a00) * a11 * h_tau * h_mu).real
        h11 = 2 * (np.conj(d1) * d1 + np.conj(a00) * a02 * h_mu**2).real
        s0, s1 = _newton_2d_step(g0, g1, h00, h01, h11)
        z0 += s0
        z1 += s1
    return z0 * h_tau, z1 * h_mu


def _kernel(plane: bool):
    """The compiled chain of the line or the plane (defined on first use: rocket-fft
    registers numba's FFTs on import)."""
    if not _CHAINS:
        import rocket_fft  # noqa: F401  (numba overloads of numpy.fft)

        _CHAINS[False] = numba.njit(**_JIT)(_chain_line)
        _CHAINS[True] = numba.njit(**_JIT)(_chain_plane)
    return _CHAINS[plane]


_CHAINS = {}


@numba.njit(**_JIT)
def _angle_plane(cov, px, py, gux, guy, hx, hy):
    """ML elevation and azimuth from C (the UPA's grid, then 2-D Newton steps in grid
    units), as ``estimators.angle_ml_plane``."""
    n = px.shape[0]
    b = np.empty(n, dtype=np.complex128)
    best = -np.inf
    x0 = 0.0
    x1 = 0.0
    for g in range(gux.shape[0]):
        for i in range(n):
            b[i] = np.exp(1j * np.pi * (px[i] * gux[g] + py[i] * guy[g]))
        val = _quad(cov, b, n)
        if val > best:
            best = val
            x0 = gux[g]
            x1 = guy[g]
    z0 = x0 / hx
    z1 = x1 / hy
    dxb = np.empty(n, dtype=np.complex128)
    dyb = np.empty(n, dtype=np.complex128)
    for _ in range(NEWTON_STEPS):
        u0 = z0 * hx
        u1 = z1 * hy
        for i in range(n):
            b[i] = np.exp(1j * np.pi * (px[i] * u0 + py[i] * u1))
            dxb[i] = 1j * np.pi * px[i] * hx * b[i]
            dyb[i] = 1j * np.pi * py[i] * hy * b[i]
        g0 = 0.0
        g1 = 0.0
        hxx = 0.0
        hyy = 0.0
        hxy = 0.0
        for i in range(n):
            cb = 0j
            cdx = 0j
            cdy = 0j
            for j in range(n):
                cb += cov[i, j] * b[j]
                cdx += cov[i, j] * dxb[j]
                cdy += cov[i, j] * dyb[j]
            dx = 1j * np.pi * px[i] * hx
            dy = 1j * np.pi * py[i] * hy
            g0 += (np.conj(dxb[i]) * cb).real
            g1 += (np.conj(dyb[i]) * cb).real
            hxx += (np.conj(dx * dxb[i]) * cb).real + (np.conj(dxb[i]) * cdx).real
            hyy += (np.conj(dy * dyb[i]) * cb).real + (np.conj(dyb[i]) * cdy).real
            hxy += (np.conj(dy * dxb[i]) * cb).real + (np.conj(dxb[i]) * cdy).real
        s0, s1 = _newton_2d_step(2 * g0, 2 * g1, 2 * hxx, 2 * hxy, 2 * hyy)
        z0 += s0
        z1 += s1
    u0 = z0 * hx
    u1 = z1 * hy
    rho = min(max(math.hypot(u0, u1), 0.0), 1.0)
    return math.acos(rho), math.atan2(u1, u0)


@numba.njit(**_JIT)
def _beamform(re, im, beam):
    """y = bᴴ R / N of the planes (N, L) and the receive beam b (N,)."""
    n, ln = re.shape
    yr = np.zeros(ln)
    yi = np.zeros(ln)
    for i in range(n):
        br, bi = beam[i].real, -beam[i].imag  # conj(beam)
        for q in range(ln):
            yr[q] += br * re[i, q] - bi * im[i, q]
            yi[q] += br * im[i, q] + bi * re[i, q]
    y = np.empty(ln, dtype=np.complex128)
    for q in range(ln):
        y[q] = complex(yr[q], yi[q]) / n
    return y


@numba.njit(**_JIT)
def _signature(re, im, k, m, f, t, tau, mu):
    """v vᴴ of the spatial signature v = R w(τ̂, μ̂)* (OFDM template)."""
    n, ln = re.shape
    wr = np.empty(ln)
    wi = np.empty(ln)
    for mm in range(m):
        et = np.exp(2j * np.pi * t[mm] * mu)
        for kk in range(k):
            wc = np.conj(et * np.exp(-2j * np.pi * f[kk] * tau))
            wr[mm * k + kk] = wc.real
            wi[mm * k + kk] = wc.imag
    v = np.empty(n, dtype=np.complex128)
    for i in range(n):
        sr = 0.0
        si = 0.0
        for q in range(ln):
            sr += re[i, q] * wr[q] - im[i, q] * wi[q]
            si += re[i, q] * wi[q] + im[i, q] * wr[q]
        v[i] = complex(sr, si)
    cov = np.empty((n, n), dtype=np.complex128)
    for i in range(n):
        for j in range(n):
            cov[i, j] = v[i] * np.conj(v[j])
    return cov


def _chain_line(rng, c, w, scale, p, grid, k, m, spacing_hz, f, t):
    re, im = _synth(rng, c, w, scale)
    u = math.cos(_angle_line(_gram(re, im), p, grid))
    beam = np.exp(1j * np.pi * p * u)
    tau, mu = _delay_doppler_ofdm(_beamform(re, im, beam), k, m, spacing_hz, f, t)
    return _angle_line(_signature(re, im, k, m, f, t, tau, mu), p, grid), tau, mu


def _chain_plane(rng, c, w, scale, px, py, gux, guy, hx, hy, k, m, spacing_hz, f, t):
    re, im = _synth(rng, c, w, scale)
    el, az = _angle_plane(_gram(re, im), px, py, gux, guy, hx, hy)
    beam = np.exp(1j * np.pi * math.cos(el) * (px * math.cos(az) + py * math.sin(az)))
    tau, mu = _delay_doppler_ofdm(_beamform(re, im, beam), k, m, spacing_hz, f, t)
    el, az = _angle_plane(_signature(re, im, k, m, f, t, tau, mu), px, py, gux, guy, hx, hy)
    return el, az, tau, mu
