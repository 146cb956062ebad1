"""Fig. mc: the right-above position-RMSE dip is the slot where the UAV arrives overhead
(docs/errata.md N1); the actual PCRB, an independent quantity, dips in the same slot."""

from __future__ import annotations

import numpy as np
import pytest

from uavisac.engine import run_montecarlo
from uavisac.params import SystemParams
from uavisac.simulation import Scenario


@pytest.mark.parametrize("uav_pos_m", [-20.0, -32.0])
def test_right_above_dip_is_the_arrival_slot(uav_pos_m):
    p = SystemParams()
    # right-above closes the gap at (v_max − v_object) = 20 m/s, 4 m per 0.2 s slot
    arrival = int(np.ceil(-uav_pos_m / ((p.max_speed_mps - 10.0) * p.slot_s)))
    s = run_montecarlo(p, Scenario(slots=12, uav_pos_m=uav_pos_m), "right-above", 0.5,
                       trials=512, seed=1).stats
    rmse = s["rmse_pos_m"].values[1:]
    pcrb = s["mean_pcrb_pos_actual"].values[1:]
    assert int(np.argmin(rmse)) + 1 == arrival
    assert int(np.argmin(pcrb)) + 1 == arrival
    assert pcrb[arrival - 1] < 0.8 * min(pcrb[arrival], pcrb[arrival - 2])  # a dip
    vel = s["rmse_vel_mps"].values
    assert vel[arrival] > 2 * vel[arrival - 1]  # no velocity information at x = 0
