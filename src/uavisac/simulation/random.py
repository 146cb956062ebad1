"""Counter-based random numbers: one independent stream per trial, bit-for-bit reproducible.

Every random number of a run is a pure function of (run seed, trial index, slot, draw index):

    u = splitmix64(trial_key(seed, trial) + counter(slot, draw)),

turned into standard normals by the Box-Muller transform. Nothing depends on the order in
which trials are run, on the batch size, the number of threads or of worker processes, so
the single-trial simulator, the Monte Carlo engine and a distributed sweep draw exactly the
same numbers for the same trial. The run seed is first spread by NumPy's
:class:`~numpy.random.SeedSequence` so that nearby seeds give unrelated keys.

SplitMix64 (Steele, Lea, Flood 2014) is a bijective 64-bit mixer with full avalanche; used on
distinct counters it passes BigCrush. All kernels compile under numba.
"""

from __future__ import annotations

import numpy as np

from uavisac._jit import jitable

#: Standard normals drawn per slot by the closed loop (2 process noise, 3 measurement noise,
#: the rest reserved so that new draws never shift existing streams).
DRAWS_PER_SLOT = 8

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S11 = np.uint64(11)
_TWO53 = 1.0 / 9007199254740992.0


def run_key(seed: int) -> np.uint64:
    """64-bit key of a run seed (spread by :class:`numpy.random.SeedSequence`)."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(f"seed={seed!r} is not allowed; allowed: an integer >= 0")
    state = np.random.SeedSequence(int(seed)).generate_state(2, dtype=np.uint32)
    return np.uint64((int(state[0]) << 32) | int(state[1]))


@jitable
def splitmix64(z):
    """The SplitMix64 finaliser of a uint64 (bijective mixing)."""
    z = z + _GOLDEN
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@jitable
def trial_key(key, trial):
    """Key of trial ``trial`` (int >= 0) of the run with key ``key`` (uint64)."""
    return splitmix64(key ^ splitmix64(np.uint64(trial)))


@jitable
def uniform(tkey, counter):
    """Uniform in (0, 1) from a trial key and a counter (53-bit resolution, never 0)."""
    bits = splitmix64(tkey + np.uint64(counter) * _GOLDEN)
    return (np.float64(bits >> _S11) + 0.5) * _TWO53


@jitable
def standard_normal(tkey, slot, draw):
    """Standard normal number ``draw`` (0 <= draw < DRAWS_PER_SLOT) of slot ``slot``.

    Box-Muller on the pair of uniforms of the pair index draw // 2: cosine branch for even
    draws, sine branch for odd ones.
    """
    pair = slot * (DRAWS_PER_SLOT // 2) + draw // 2
    u1 = uniform(tkey, 2 * pair)
    u2 = uniform(tkey, 2 * pair + 1)
    r = np.sqrt(-2.0 * np.log(u1))
    if draw % 2 == 0:
        return r * np.cos(2.0 * np.pi * u2)
    return r * np.sin(2.0 * np.pi * u2)
