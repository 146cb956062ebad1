"""Issue 17, defect 8: chunks sized by elapsed time, statistics unchanged.

An adaptive run (the default ``chunk=None``) starts with one block per thread and sizes
later chunks from the measured rate to take about ``checkpoint_s``; since every chunk but
the last is a multiple of BLOCK, its sums are bit for bit those of fixed chunks.
"""

from __future__ import annotations

import numpy as np
import pytest

from uavisac.engine import montecarlo as mc
from uavisac.engine.montecarlo import BLOCK, run_montecarlo


@pytest.mark.parametrize("last_n,last_s,threads,max_n,target,expected", [
    (128, 0.1, 2, 10**6, 5.0, 8 * 128),        # 6400 wanted, growth capped at 8x
    (1024, 1.0, 2, 10**6, 5.0, 5120),          # 5120 trials in ~5 s: a multiple of 128
    (1024, 1.0, 2, 10**6, 5.3, 5376),          # 5427 rounded down to 42 x 128
    (128, 20.0, 2, 10**6, 5.0, 128),           # slower than the target: one block per thread
    (64, 0.001, 1, 256, 5.0, 256),             # the buffer caps it
    (64, 0.0, 1, 10**6, 5.0, 512),             # no time measured: growth cap
    (64, 1.0, 4, 192, 5.0, 192),               # buffer below one block per thread
])
def test_next_chunk_sizes(last_n, last_s, threads, max_n, target, expected):
    n = mc._next_chunk(last_n, last_s, threads, max_n, target)
    assert n == expected
    assert n % BLOCK == 0


def test_next_chunk_tracks_the_rate():
    """A run whose rate falls 10x mid-way gets chunks 10x smaller, about target_s each."""
    rate = 1000.0  # trials/s
    n, sizes = 64, []
    for k in range(12):
        if k == 6:
            rate /= 10
        n = mc._next_chunk(n, n / rate, 1, 10**6, 5.0)
        sizes.append(n)
    assert sizes[5] == 64 * (5000 // 64)  # ~5 s at 1000 trials/s
    assert sizes[-1] == 64 * (500 // 64)  # ~5 s at 100 trials/s
    for s, r in ((sizes[5], 1000.0), (sizes[-1], 100.0)):  # within one block's time
        assert 5.0 - BLOCK / r < s / r <= 5.0


@pytest.mark.parametrize("checkpoint_s", [1e-9, 1e9])
def test_adaptive_chunks_are_bit_identical_to_fixed_ones(checkpoint_s):
    kw = dict(trials=5 * BLOCK + 17, slots=6, seed=3, trace_trials=(2, 300))
    ref = run_montecarlo(chunk=BLOCK, threads=1, **kw)
    done = []
    res = run_montecarlo(threads=1, checkpoint_s=checkpoint_s,
                         progress=lambda d, t: done.append(d // 6), **kw)
    assert np.array_equal(res.sums, ref.sums, equal_nan=True)
    assert np.array_equal(res.traces, ref.traces, equal_nan=True)
    sizes = np.diff([0, *done])
    assert sizes[0] == BLOCK  # the first chunk: one block per thread
    assert all(s % BLOCK == 0 for s in sizes[:-1]) and done[-1] == kw["trials"]
    if checkpoint_s < 1:  # every chunk takes longer than the target: one block each
        assert list(sizes) == [BLOCK] * 5 + [17]
    else:  # far below the target: each chunk 8x the last, until the trials run out
        assert list(sizes) == [BLOCK, kw["trials"] - BLOCK]
