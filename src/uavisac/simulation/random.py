"""Counter-based random numbers: one independent stream per trial, bit-for-bit reproducible.

Every random number of a run is a pure function of (run seed, trial index, slot, draw index):

    u = splitmix64(trial_key(seed, trial) + counter(slot, draw)),

turned into standard normals by the inverse normal CDF (Wichura's AS241). Nothing depends
on the order in which trials are run, on the batch size, the number of threads or of worker
processes, so the single-trial simulator, the Monte Carlo engine and a distributed sweep draw
exactly the same numbers for the same trial. The run seed is first spread by NumPy's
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


#: Largest run seed (seeds are 0 .. 2**64 − 1, the documented range everywhere).
SEED_MAX = 2**64 - 1


def run_key(seed: int) -> np.uint64:
    """64-bit key of a run seed in 0..SEED_MAX (spread by :class:`numpy.random.SeedSequence`)."""
    if (isinstance(seed, bool) or not isinstance(seed, int | np.integer)
            or not 0 <= seed <= SEED_MAX):
        raise ValueError(f"seed={seed!r} is not allowed; allowed: an integer in "
                         "[0, 2**64 - 1]")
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
def ndtri(p):
    """Inverse of the standard normal CDF, Wichura's algorithm AS241 (PPND16).

    Relative accuracy about 1e-16 on (0, 1) (tested against ``scipy.special.ndtri``). A
    rational function of degree 7 for ``|p − 0.5|`` <= 0.425, and of √(−log min(p, 1 − p))
    in the tails.
    """
    q = p - 0.5
    if abs(q) <= 0.425:
        r = 0.180625 - q * q
        num = (((((((2509.0809287301226727 * r + 33430.575583588128105) * r
                    + 67265.770927008700853) * r + 45921.953931549871457) * r
                  + 13731.693765509461125) * r + 1971.5909503065514427) * r
                + 133.14166789178437745) * r + 3.3871328727963666080)
        den = (((((((5226.4952788528545610 * r + 28729.085735721942674) * r
                    + 39307.895800092710610) * r + 21213.794301586595867) * r
                  + 5394.1960214247511077) * r + 687.18700749205790830) * r
                + 42.313330701600911252) * r + 1.0)
        return q * num / den
    r = p if q < 0.0 else 1.0 - p
    r = np.sqrt(-np.log(r))
    if r <= 5.0:
        r = r - 1.6
        num = (((((((7.74545014278341407640e-4 * r + 2.27238449892691845833e-2) * r
                    + 2.41780725177450611770e-1) * r + 1.27045825245236838258) * r
                  + 3.64784832476320460504) * r + 5.76949722146069140550) * r
                + 4.63033784615654529590) * r + 1.42343711074968357734)
        den = (((((((1.05075007164441684324e-9 * r + 5.47593808499534494600e-4) * r
                    + 1.51986665636164571966e-2) * r + 1.48103976427480074590e-1) * r
                  + 6.89767334985100004550e-1) * r + 1.67638483018380384940) * r
                + 2.05319162663775882187) * r + 1.0)
    else:
        r = r - 5.0
        num = (((((((2.01033439929228813265e-7 * r + 2.71155556874348757815e-5) * r
                    + 1.24266094738807843860e-3) * r + 2.65321895265761230930e-2) * r
                  + 2.96560571828504891230e-1) * r + 1.78482653991729133580) * r
                + 5.46378491116411436990) * r + 6.65790464350110377720)
        den = (((((((2.04426310338993978564e-15 * r + 1.42151175831644588870e-7) * r
                    + 1.84631831751005468180e-5) * r + 7.86869131145613259100e-4) * r
                  + 1.48753612908506148525e-2) * r + 1.36929880922735805310e-1) * r
                + 5.99832206555887937690e-1) * r + 1.0)
    z = num / den
    return -z if q < 0.0 else z


@jitable
def standard_normal(tkey, slot, draw):
    """Standard normal number ``draw`` (0 <= draw < DRAWS_PER_SLOT) of slot ``slot``.

    The inverse normal CDF (:func:`ndtri`) of the uniform with counter
    slot · DRAWS_PER_SLOT + draw: one uniform per normal, no rejection, so every draw has a
    fixed place in the trial's stream.
    """
    return ndtri(uniform(tkey, slot * DRAWS_PER_SLOT + draw))
