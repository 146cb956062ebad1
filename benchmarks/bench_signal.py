"""Signal-level speed (issue 20): one paper-size slot by each method, and the closed loop.

Part 1 — one slot's echo processing (N_t = N_r = 32, OFDM 100 × 100 at 120 kHz, the
paper's SNR at d ≈ 71 m): ``estimate_slot`` with ``method`` = ``einsum`` (the code before
the speed-up), ``matmul`` (the batched NumPy path: BLAS contractions) and ``numba`` (the
compiled chain with rocket-fft's FFTs), each on batches of ``--batch`` trials with one seed
per trial (and einsum/matmul also on single trials, as the closed loop calls them). The
cases run in ABBA order (forward, then backward, ``--rounds`` times) so that a shared
machine's load falls on all of them alike; each measurement is ms per trial, the best and
the median are printed.

Part 2 — the closed loop (line, ``proposed``, the paper's parameters, QoS off, the same
waveform): ``simulate`` (one trial of ``--slots`` slots) and ``run_montecarlo`` (``--trials``
trials of ``--slots`` slots, ``threads=1``), with the echo processing of the code before
(``einsum``, substituted for the default in ``simulation.signal_loop``) and the default
(``auto``: numba here), in ABBA order; trial-steps per second (wall clock). ``--geometry
plane``: the same for the plane (8 × 4 UPA, the default plane scenario).

The load average is printed before and after; quote it with the numbers. Not a test.

Usage::

    PYTHONPATH=src .venv/bin/python benchmarks/bench_signal.py --rounds 3
"""

from __future__ import annotations

import argparse
import functools
import math
import os
import statistics
import time

import numpy as np

from uavisac.params import SystemParams
from uavisac.sensing.arrays import transmit_beam
from uavisac.sensing.echo import EchoBatch
from uavisac.sensing.estimators import estimate_slot
from uavisac.sensing.waveforms import Ofdm

WAVEFORM = {"kind": "ofdm", "subcarriers": 100, "subcarrier_spacing_hz": 120e3,
            "symbols": 100}


def slot_args(trials: int, seed: int = 0, plane: bool = False) -> dict:
    """Inputs of a paper-size EchoBatch: 32 antennas (the plane: the 8 × 4 UPA), OFDM
    100 × 100, SNR ≈ 63 dB."""
    p = SystemParams()
    wf = Ofdm(100, 120e3, 100)
    rng = np.random.default_rng(seed)
    d = math.hypot(50.0, p.altitude_m) + rng.uniform(-1, 1, trials)
    phi = np.arctan2(p.altitude_m, 50.0) + rng.uniform(-0.01, 0.01, trials)
    amp = np.sqrt(p.tx_power_w * p.beta_r / d**4) * np.exp(-4j * np.pi * d / p.wavelength_m)
    az = rng.uniform(-0.5, 0.5, trials) if plane else None
    return dict(waveform=wf, n_tx=p.n_tx, n_rx=p.n_rx, amplitude=amp,
                beam=transmit_beam(p.n_tx, phi + 1e-3, None if az is None else az + 1e-3),
                elevation_rad=phi, delay_s=2 * d / 299792458.0,
                doppler_hz=rng.uniform(-3e3, 3e3, trials), noise_w=p.radar_noise_w,
                seed=rng.integers(0, 2**62, trials), azimuth_rad=az)


def time_slot(method: str, args: dict, per_trial: bool) -> float:
    """ms per trial of one call on the whole batch (or one call per trial)."""
    n = len(args["amplitude"])
    if per_trial:
        batches = [EchoBatch(**{k: (v[t:t + 1] if isinstance(v, np.ndarray) else v)
                                for k, v in args.items()}) for t in range(n)]
    else:
        batches = [EchoBatch(**args)]
    t0 = time.perf_counter()
    for b in batches:
        estimate_slot(b, method=method)
    return 1e3 * (time.perf_counter() - t0) / n


def closed_loop(kind: str, method: str, trials: int, slots: int,
                geometry: str = "line") -> float:
    """Trial-steps per second of simulate (one trial) or montecarlo with ``method``."""
    from uavisac.engine.montecarlo import run_montecarlo
    from uavisac.simulation import signal_loop
    from uavisac.simulation.scenario import Scenario
    from uavisac.simulation.simulator import simulate

    signal_loop.estimate_slot = functools.partial(estimate_slot, method=method)
    params = SystemParams(rate_threshold_bps_hz=0.0)
    sc = Scenario(slots=slots, measurement_model="signal", waveform=WAVEFORM, geometry=geometry)
    t0 = time.perf_counter()
    if kind == "simulate":
        simulate(params, sc, "proposed", seed=1)
        return slots / (time.perf_counter() - t0)
    r = run_montecarlo(params, sc, trials=trials, seed=1, threads=1)
    return r.trial_steps_per_s


def abba(cases, rounds):
    """Run each case's thunk in ABBA order ``rounds`` times; {name: [values]}."""
    out = {name: [] for name, _ in cases}
    for r in range(rounds):
        order = cases if r % 2 == 0 else cases[::-1]
        for name, fn in order:
            out[name].append(fn())
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=4)
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--slots", type=int, default=10)
    ap.add_argument("--trials", type=int, default=4)
    ap.add_argument("--skip-loop", action="store_true")
    ap.add_argument("--geometry", choices=("line", "plane"), default="line")
    a = ap.parse_args()
    print(f"load average before: {os.getloadavg()}; OPENBLAS_NUM_THREADS="
          f"{os.environ.get('OPENBLAS_NUM_THREADS', '(unset)')}")
    plane = a.geometry == "plane"
    args = slot_args(a.batch, plane=plane)
    for m in ("einsum", "matmul", "numba"):  # warm-up (numba: compile or load the cache)
        time_slot(m, slot_args(1, plane=plane), False)
    cases = [("einsum, 1 trial per call (before)", lambda: time_slot("einsum", args, True)),
             (f"einsum, {a.batch} per call", lambda: time_slot("einsum", args, False)),
             ("matmul, 1 trial per call", lambda: time_slot("matmul", args, True)),
             (f"matmul, {a.batch} per call", lambda: time_slot("matmul", args, False)),
             ("numba, per trial", lambda: time_slot("numba", args, False))]
    res = abba(cases, a.rounds)
    print(f"\none paper-size slot ({a.geometry}, 32 antennas, OFDM 100 x 100), {a.batch} trials, "
          f"{a.rounds} rounds ABBA: ms per trial (best / median) and trial-slots/s (best)")
    for name, v in res.items():
        print(f"  {name:36s} {min(v):7.1f} / {statistics.median(v):7.1f} ms"
              f"   {1e3 / min(v):6.1f} /s")
    if not a.skip_loop:
        g = a.geometry
        closed_loop("simulate", "auto", 1, 2, g)  # warm-up
        cases = [("simulate, before (einsum)",
                  lambda: closed_loop("simulate", "einsum", 1, a.slots, g)),
                 ("simulate, after (auto)",
                  lambda: closed_loop("simulate", "auto", 1, a.slots, g)),
                 ("montecarlo, before (einsum)",
                  lambda: closed_loop("montecarlo", "einsum", a.trials, a.slots, g)),
                 ("montecarlo, after (auto)",
                  lambda: closed_loop("montecarlo", "auto", a.trials, a.slots, g))]
        res = abba(cases, a.rounds)
        print(f"\nclosed loop, {g}, proposed, {a.slots} slots ({a.trials} trials for "
              f"montecarlo, 1 thread): trial-steps/s (best / median)")
        for name, v in res.items():
            print(f"  {name:36s} {max(v):7.1f} / {statistics.median(v):7.1f}")
    print(f"\nload average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
