"""Experiments of paper Sec. IV: figures with their data (PNG, PDF, CSV).

:data:`FIGURES` maps a figure name (as in ``uavisac figure NAME``) to ``module:function``;
each function takes ``out_dir`` (a :class:`pathlib.Path`) and keyword options and returns the
list of files written. ``uavisac figure NAME`` writes ``figNAME.png``, ``.pdf`` and ``.csv``
(e.g. ``figmc.*``); ``uavisac reproduce`` puts each figure into ``figNAME/``.
"""

#: Figure name (``uavisac figure NAME``) -> ``"module:function"`` that makes it.
FIGURES: dict[str, str] = {
    "2a": "uavisac.experiments.fig2a:make_figure",
    "2b": "uavisac.experiments.fig2b:make_figure",
    "2b-closed-loop": "uavisac.experiments.fig_sweep:make_figure",
    "2c": "uavisac.experiments.fig2c:make_figure",
    "mc": "uavisac.experiments.fig_mc:make_figure",
    "policies": "uavisac.experiments.fig_policies:make_figure",
    "steady-state": "uavisac.experiments.fig_steady_state:make_figure",
    "plane": "uavisac.experiments.fig_plane:make_figure",
    "calibration": "uavisac.experiments.fig_calibration:make_figure",
    "objects": "uavisac.experiments.fig_objects:make_figure",
}
