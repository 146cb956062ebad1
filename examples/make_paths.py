"""Write the example object paths of the plane geometry: ``python examples/make_paths.py``.

``road_bend.csv`` (a road with a 90° bend) and ``roundabout.csv`` (two laps of a circle);
see :mod:`uavisac.simulation.paths`.
"""

from pathlib import Path

from uavisac.simulation.paths import road_bend, roundabout, write_path_csv

if __name__ == "__main__":
    here = Path(__file__).parent
    write_path_csv(here / "road_bend.csv", road_bend())
    write_path_csv(here / "roundabout.csv", roundabout())
