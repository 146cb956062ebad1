"""The contract cases: every built-in policy of both geometries under several truth models
(CV, bounded speed, a given path, a coordinated turn, climbing). 130 trials (three blocks of
64, the last partial) are run per case; trial 129 is traced; ``simulate`` runs trial 5."""

from pathlib import Path

from uavisac.simulation.scenario import Scenario

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
LINE_PATH = HERE / "contract_line_path.csv"

LINE = ["proposed", "paper-sca", "fixed-angle", "right-above", "receding-horizon"]
PLANE = ["proposed", "fixed-angle", "right-above", "receding-horizon"]

CASES = []
for i, p in enumerate(LINE):
    CASES.append((f"line-{p}", p, None, dict(slots=40), 3 + i))
    CASES.append((f"line-{p}-tau", p, None, dict(slots=40, object_speed_tau_s=5.0), 11 + i))
CASES.append(("line-proposed-path", "proposed", None,
              dict(slots=40, trajectory_csv="LINE_PATH"), 6))
CASES.append(("line-receding-path", "receding-horizon", None,
              dict(slots=40, trajectory_csv="LINE_PATH"), 7))
for i, p in enumerate(PLANE):
    CASES.append((f"plane-{p}", p, None, dict(slots=25, geometry="plane", object_vy_mps=3.0),
                  21 + i))
    CASES.append((f"plane-{p}-turn", p, None,
                  dict(slots=25, geometry="plane", object_turn_rate_dps=6.0), 31 + i))
    CASES.append((f"plane-{p}-climb", p, {"max_climb_mps": 2.0},
                  dict(slots=25, geometry="plane", object_vy_mps=-2.0), 41 + i))
CASES.append(("plane-proposed-road", "proposed", None,
              dict(slots=25, geometry="plane", trajectory_csv="ROAD"), 51))
CASES.append(("plane-receding-road", "receding-horizon", None,
              dict(slots=25, geometry="plane", trajectory_csv="ROAD"), 52))


def scenario_of(kw: dict) -> Scenario:
    """The case's Scenario (the path placeholders replaced by the files)."""
    kw = dict(kw)
    if kw.get("trajectory_csv") == "LINE_PATH":
        kw["trajectory_csv"] = str(LINE_PATH)
    elif kw.get("trajectory_csv") == "ROAD":
        kw["trajectory_csv"] = str(ROOT / "examples" / "road_bend.csv")
    return Scenario(**kw)
