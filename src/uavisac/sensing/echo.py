"""Echo synthesis of one slot, trial by trial, in blocks that fit in memory.

The received slot of each trial is the N_r × N_sym matrix (the paper's r_n(t) sampled at the
resource elements, the known symbols removed; :mod:`.waveforms`)

    R = α c ⊗ w(τ, μ) + Z,   c = b(φ) (a(φ)ᴴ f),   α = √(P_A G_r) e^{−j4πd/λ},

with Z white complex Gaussian noise of variance σ² per entry (``noise_w``). Its energy is
|α|² |a(φ)ᴴ f|² N_r N_sym: the paper's P_A N_sym N_t N_r G_r for an aligned beam, less by
|a(φ)ᴴ f|²/N_t for a misaligned one.

Memory: one trial's echo takes 16 N_r N_sym bytes (complex128). :func:`plan_blocks`
estimates the memory of a slot first and splits it into blocks of whole OFDM symbols (or
4096 single-carrier samples) processed one after the other; the noise of each block comes
from its own seed, so that a block regenerated in a second pass is the same block
(:meth:`EchoBatch.block`). An echo whose smallest block does not fit is refused with a
:class:`~uavisac.params.ParameterError`.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from uavisac.params import ParameterError
from uavisac.sensing.arrays import steering
from uavisac.sensing.waveforms import Ofdm, Waveform

#: Bytes of one complex128 sample.
COMPLEX_BYTES = 16
#: Default memory budget of one slot's processing, bytes (``memory_bytes``).
DEFAULT_MEMORY_BYTES = 512 * 2**20
#: Work arrays of the estimators per resource element and trial (template, beamformed
#: record, the 2-D periodogram at 2× oversampling, Newton work), in samples.
WORK_SAMPLES_PER_ELEMENT = 10
#: Copies of a block held while it is synthesised (signal, two noise parts).
BLOCK_COPIES = 3


@dataclasses.dataclass(frozen=True)
class BlockPlan:
    """How one slot's echoes are processed.

    Attributes
    ----------
    trials_per_batch : int
        Trials synthesised together.
    block_len : int
        Resource elements per block (a multiple of the OFDM subcarriers).
    n_blocks : int
        Blocks per slot.
    bytes_per_trial : int
        Estimated peak bytes of one trial with that block length.
    """

    trials_per_batch: int
    block_len: int
    n_blocks: int
    bytes_per_trial: int


def slot_bytes(waveform: Waveform, n_rx: int, block_len: int) -> int:
    """Estimated peak memory of one trial's slot (bytes) with blocks of ``block_len``."""
    n = waveform.resource_elements
    return COMPLEX_BYTES * (WORK_SAMPLES_PER_ELEMENT * n + BLOCK_COPIES * n_rx * block_len
                            + n_rx * n_rx)


def plan_blocks(waveform: Waveform, n_rx: int, trials: int,
                memory_bytes: int = DEFAULT_MEMORY_BYTES) -> BlockPlan:
    """Choose trial batches and time blocks so that one batch fits in ``memory_bytes``.

    Whole echoes (one block) if they fit, else blocks of whole OFDM symbols (or of 4096
    single-carrier samples).

    Raises
    ------
    ParameterError
        If one trial with the smallest block does not fit (names ``memory_bytes``, the
        estimate and the waveform's size).
    """
    n = waveform.resource_elements
    unit = waveform.subcarriers if isinstance(waveform, Ofdm) else min(n, 4096)
    smallest = slot_bytes(waveform, n_rx, unit)
    if smallest > memory_bytes:
        raise ParameterError(
            f"parameter memory_bytes={memory_bytes} too small for the echo: one trial of "
            f"{n} resource elements x {n_rx} antennas needs at least {smallest} bytes "
            f"({smallest / 2**20:.1f} MiB); allowed: fewer symbols or antennas, or a larger "
            "memory limit")
    whole = slot_bytes(waveform, n_rx, n)
    if whole <= memory_bytes:
        return BlockPlan(max(1, min(trials, memory_bytes // whole)), n, 1, whole)
    units = max(1, (memory_bytes - slot_bytes(waveform, n_rx, 0))
                // (COMPLEX_BYTES * BLOCK_COPIES * n_rx * unit))
    block = int(min(n, units * unit))
    return BlockPlan(1, block, math.ceil(n / block), slot_bytes(waveform, n_rx, block))


def block_generator(seed: int, index: int) -> np.random.Generator:
    """The generator of block ``index`` of the noise with seed ``seed``:
    PCG64(SeedSequence([seed, index])) (its standard normals are the real parts, then the
    imaginary parts, of the block's samples)."""
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence([seed, index])))


@dataclasses.dataclass
class EchoBatch:
    """The echoes of a batch of trials of one slot, synthesised block by block.

    Attributes
    ----------
    waveform : Waveform
    n_tx, n_rx : int
        N_t, N_r.
    amplitude : numpy.ndarray
        α per trial (complex, √W: √(P_A G_r) with the channel phase), shape (T,).
    beam : numpy.ndarray
        Transmit beams f, shape (T, N_t).
    elevation_rad, delay_s, doppler_hz : numpy.ndarray
        True φ (rad), τ (s), μ (Hz), shape (T,).
    noise_w : float
        σ², W (per resource element and antenna).
    seed : int or numpy.ndarray
        Seed of the noise: an int, one stream for the batch (each block:
        ``SeedSequence([seed, block])``, shape (T, N_r, L)); or T ints, one stream per trial
        (trial t's block: ``SeedSequence([seed[t], block])``, shape (N_r, L)), so that a
        trial's samples are those of a batch of that trial alone with the int ``seed[t]``,
        whatever the batch it is in.
    azimuth_rad : numpy.ndarray or None
        True θ (rad) in the plane (the UPA); None in the line (the ULA).
    """

    waveform: Waveform
    n_tx: int
    n_rx: int
    amplitude: np.ndarray
    beam: np.ndarray
    elevation_rad: np.ndarray
    delay_s: np.ndarray
    doppler_hz: np.ndarray
    noise_w: float
    seed: int | np.ndarray
    azimuth_rad: np.ndarray | None = None

    def __post_init__(self):
        self.waveform.check_target(self.delay_s, self.doppler_hz)
        if not (math.isfinite(self.noise_w) and self.noise_w > 0):
            raise ParameterError(f"parameter noise_w={self.noise_w!r} out of range; allowed: "
                                 "> 0 W")
        self._w = None
        if np.ndim(self.seed) == 1:
            seeds = np.asarray(self.seed)
            if len(seeds) != self.trials or not np.issubdtype(seeds.dtype, np.integer):
                raise ParameterError(f"parameter seed of shape {seeds.shape} and dtype "
                                     f"{seeds.dtype} not allowed; allowed: an int or "
                                     f"{self.trials} ints (one per trial)")

    @property
    def trials(self) -> int:
        """T, trials in the batch."""
        return len(self.amplitude)

    def array_response(self) -> np.ndarray:
        """c = b(φ) (a(φ)ᴴ f) per trial, shape (T, N_r)."""
        a = steering(self.n_tx, self.elevation_rad, self.azimuth_rad)
        g = np.sum(np.conj(a) * self.beam, axis=-1)
        return steering(self.n_rx, self.elevation_rad, self.azimuth_rad) * g[:, None]

    def template(self) -> np.ndarray:
        """w(τ, μ) per trial, shape (T, N_sym) (computed once)."""
        if self._w is None:
            self._w = self.waveform.template(self.delay_s, self.doppler_hz)
        return self._w

    def block(self, index: int, block_len: int) -> np.ndarray:
        """Block ``index`` of the echo: elements [index L, (index + 1) L), shape (T, N_r, L').

        The same (index, block_len) gives the same samples every time.
        """
        lo = index * block_len
        hi = min(self.waveform.resource_elements, lo + block_len)
        w = self.template()[:, lo:hi]
        c = self.array_response() * self.amplitude[:, None]
        shape = (self.trials, self.n_rx, hi - lo)
        if np.ndim(self.seed) == 0:
            rng = block_generator(int(self.seed), index)
            out = rng.standard_normal(shape) + 1j * rng.standard_normal(shape)
        else:  # one stream per trial: (a, b) -> a + jb exactly as above, without temporaries
            out = np.empty(shape, dtype=complex)
            for t, seed in enumerate(self.seed):
                rng = block_generator(int(seed), index)
                out[t].real = rng.standard_normal(shape[1:])
                out[t].imag = rng.standard_normal(shape[1:])
        out *= math.sqrt(self.noise_w / 2.0)
        out += c[:, :, None] * w[:, None, :]
        return out

    def noiseless(self) -> np.ndarray:
        """The noise-free echo α c ⊗ w, shape (T, N_r, N_sym)."""
        c = self.array_response() * self.amplitude[:, None]
        return c[:, :, None] * self.template()[:, None, :]
