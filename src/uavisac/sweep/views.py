"""Views of a sweep store: a metric's steady-state value against a grid axis.

The steady-state value of a per-slot statistic is its plain mean over the last half of the
slots, slots ``N − ceil(N/2) + 1 .. N`` (e.g. 151..300 for N = 300); slot 0 (the prior) is
never included. Besides the stored statistics, ``mean_elev_deg`` (the mean elevation angle
in degrees) can be asked for.

Grid axes that are neither the x axis, the hue nor the facet must be singletons, or be
fixed with ``sel`` (``--sel NAME=VALUE``); they are never averaged, since an average over
policies or parameter values would rarely mean anything. Points that are not done yet are
NaN (gaps in the plot, empty cells in the CSV).
"""

from __future__ import annotations

import io
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from uavisac.params import ParameterError
from uavisac.sweep.store import stat_names, suggest

#: Metrics computed from a stored statistic: name -> (stored name, function, units).
DERIVED = {"mean_elev_deg": ("mean_elev_rad", np.degrees, "deg")}

#: Human names of the metrics (axis labels); units are added as "(unit)".
METRIC_LABELS = {
    "time_s": "time", "rmse_pos_m": "position RMSE", "rmse_vel_mps": "velocity RMSE",
    "mean_err_pos_m": "mean position error", "mean_err_vel_mps": "mean velocity error",
    "mean_abs_rel_pos_m": "mean |relative position|", "mean_elev_rad": "mean elevation angle",
    "mean_elev_deg": "mean elevation angle",
    "mean_pcrb_pos_pred": "predicted PCRB, position",
    "mean_pcrb_vel_pred": "predicted PCRB, velocity",
    "mean_pcrb_weighted_pred": "weighted predicted PCRB",
    "mean_pcrb_pos_actual": "actual PCRB, position",
    "mean_pcrb_vel_actual": "actual PCRB, velocity",
    "mean_pcrb_weighted_actual": "weighted actual PCRB",
    "mean_cov_pos_pos": "filter variance, position",
    "mean_cov_vel_vel": "filter variance, velocity",
    "mean_trace_Mp": "trace of the prediction MSE M_p", "nees_mean": "mean NEES",
    "nees_lo95": "NEES band, lower edge", "nees_hi95": "NEES band, upper edge",
    "mean_rate_bps_hz": "communication rate", "qos_violation_rate": "QoS violation rate",
    "qos_infeasible_rate": "QoS-infeasible rate", "mean_design_iters": "design iterations",
}
_UNIT_TEXT = {"m2": "m²", "m2/s2": "m²/s²", "1": "", "mixed": "", "mixed (m2 + m2/s2)": ""}


def unit_text(units: str) -> str:
    """The unit suffix of a label: a space and the unit in parentheses, for a unit string of
    the store (empty for dimensionless or mixed units)."""
    u = _UNIT_TEXT.get(units, units)
    return f" ({u})" if u else ""


def metric_label(name: str, units: str) -> str:
    """Axis label of a metric: human name and unit, e.g. ``position RMSE (m)``."""
    return METRIC_LABELS.get(name, name.replace("_", " ")) + unit_text(units)


def axis_label(name: str) -> str:
    """Axis label of a grid axis: meaning, symbol and unit, e.g. ``UAV altitude H (m)``."""
    from uavisac.params import PARAM_SPECS

    spec = PARAM_SPECS.get(name)
    if spec is None:
        return name
    meaning = spec.meaning.split(" (")[0]
    return f"{meaning} {spec.symbol}{unit_text(spec.unit)}"


def metric_names() -> list[str]:
    """Metrics a view can show: every stored statistic and the derived ones."""
    return stat_names() + list(DERIVED)


def steady_slots(n_slots: int) -> slice:
    """Slot range of the steady state: the last ceil(N/2) of slots 1..N."""
    return slice(n_slots - math.ceil(n_slots / 2) + 1, n_slots + 1)


def steady_state(ds, metric: str):
    """Steady-state value of ``metric`` per grid point (DataArray over the grid axes)."""
    if metric in DERIVED:
        stored, fn, units = DERIVED[metric]
    elif metric in stat_names():
        stored, fn, units = metric, None, ds[metric].attrs.get("units", "")
    else:
        known = metric_names()
        raise ParameterError(f"unknown metric {metric!r}{suggest(metric, known)} "
                             f"(known: {', '.join(known)})")
    n = int(ds["slot"].values[-1])
    out = ds[stored].isel(slot=steady_slots(n)).mean("slot")
    if fn is not None:
        out = fn(out)
    out.name = metric
    out.attrs = {"units": units}
    return out


def _coord_value(ds, axis: str, text: Any):
    values = ds[axis].values
    if values.dtype.kind in "fiu" and isinstance(text, str):
        try:
            v: Any = float(text)
        except ValueError:
            raise ParameterError(f"--sel {axis}={text!r}: not a number") from None
    else:
        v = text
    for c in values:
        if (isinstance(v, float) and values.dtype.kind in "fiu" and float(c) == v) or c == v:
            return c.item() if hasattr(c, "item") else c
    shown = ", ".join(_fmt(c) for c in values)
    raise ParameterError(f"--sel {axis}={text}: not a grid value (values: {shown})")


def _fmt(v: Any) -> str:
    if isinstance(v, float | np.floating):
        return f"{float(v):g}"
    return str(v)


def parse_sel(items: list[str] | None) -> dict[str, str]:
    """``NAME=VALUE`` strings into a dict; an axis fixed twice with different values is
    refused (the same value twice is accepted; numbers compare as numbers)."""
    from uavisac.params import parse_assignment

    out: dict[str, str] = {}
    for item in items or []:
        name, value = parse_assignment(item, "--sel")
        if name in out and not _same_text(out[name], value):
            raise ParameterError(f"--sel {name} is given twice with different values "
                                 f"({out[name]} and {value}); give it once")
        out.setdefault(name, value)
    return out


def _same_text(a: str, b: str) -> bool:
    try:
        return float(a) == float(b)
    except ValueError:
        return a == b


def select_view(ds, x: str, y: str, hue: str | None = None, facet: str | None = None,
                sel: Mapping[str, Any] | None = None):
    """The steady-state ``y`` as a DataArray over (facet, hue, x) (those given).

    Raises
    ------
    ParameterError
        For unknown axes or metrics, an axis named twice, and for a grid axis with several
        values that is neither shown nor fixed with ``sel``.
    """
    axes = [d for d in ds[stat_names()[0]].dims if d != "slot"]
    shown = [a for a in (facet, hue, x) if a is not None]
    sel = dict(sel or {})
    for role, a in [("--x", x), ("--hue", hue), ("--facet", facet)] + [
            ("--sel", a) for a in sel]:
        if a is not None and a not in axes:
            raise ParameterError(f"{role} {a!r} is not a grid axis of this store{suggest(a, axes)}"
                                 f" (axes: {', '.join(axes)})")
    if len(set(shown)) != len(shown) or set(shown) & set(sel):
        raise ParameterError("each grid axis can be named only once among --x, --hue, "
                             "--facet and --sel")
    ds = ds.sel({a: _coord_value(ds, a, v) for a, v in sel.items()})
    for a in axes:
        if a in shown or a in sel:
            continue
        if ds.sizes[a] > 1:
            vals = ", ".join(_fmt(v) for v in ds[a].values)
            raise ParameterError(
                f"grid axis {a!r} has {ds.sizes[a]} values ({vals}); show it with --hue {a} "
                f"or --facet {a}, or pick one with --sel {a}=VALUE")
    ds = ds.squeeze([a for a in axes if a not in shown and a in ds.dims], drop=False)
    view = steady_state(ds, y).transpose(*shown)
    return view.compute()


def check_figure_name(out: Path) -> str:
    """The format of the figure file ``out`` (png without a suffix); other suffixes refused."""
    out = Path(out)
    fmt = out.suffix.lstrip(".").lower() or "png"
    if fmt not in ("png", "pdf", "svg"):
        raise ParameterError(f"--out {str(out)!r}: use a .png, .pdf or .svg file name")
    return fmt


def plot_view(view, x: str, hue: str | None, facet: str | None, out: Path,
              title: str | None = None) -> list[Path]:
    """Plot a view (from :func:`select_view`) to ``out`` and its data to ``out``.csv."""
    from uavisac.io import atomic_write_bytes, new_figure, write_csv

    out = Path(out)
    fmt = check_figure_name(out)
    facets = list(view[facet].values) if facet else [None]
    hues = list(view[hue].values) if hue else [None]
    xs = view[x].values
    categorical = xs.dtype.kind not in "fiu"
    pos = np.arange(len(xs)) if categorical else xs.astype(float)
    # constrained layout places the title above the facets' own titles (no overlap)
    fig, axs = new_figure(1, len(facets), figsize=(4.8 * len(facets), 3.8), squeeze=False,
                          sharey=True, layout="constrained")
    units = view.attrs.get("units", "")
    rows: dict[str, list] = {k: [] for k in ([facet] if facet else []) + ([hue] if hue else [])
                             + [x, view.name]}
    for ax, fv in zip(axs[0], facets, strict=True):
        for hv in hues:
            sub = view
            if facet:
                sub = sub.sel({facet: fv})
            if hue:
                sub = sub.sel({hue: hv})
            y = np.asarray(sub.values, dtype=float)
            ax.plot(pos, y, marker="o", ms=4,
                    label=f"{axis_label(hue).split(' (')[0]} = {_fmt(hv)}" if hue else None)
            for xv, yv in zip(xs, y, strict=True):
                if facet:
                    rows[facet].append(fv)
                if hue:
                    rows[hue].append(hv)
                rows[x].append(xv)
                rows[view.name].append(float(yv))
        if categorical:
            ax.set_xticks(pos, [str(v) for v in xs])
        ax.set_xlabel(axis_label(x))
        if facet:
            ax.set_title(f"{axis_label(facet).split(' (')[0]} = {_fmt(fv)}")
        ax.grid(True, alpha=0.3)
        if hue:
            ax.legend(fontsize=8)
    axs[0][0].set_ylabel(f"{metric_label(view.name, units)}, steady state")
    if title:
        fig.suptitle(title, fontsize=9)
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, bbox_inches="tight", **({"dpi": 150} if fmt == "png" else {}))
    atomic_write_bytes(out, buf.getvalue())
    import matplotlib.pyplot as plt

    plt.close(fig)
    csv = write_csv(out.with_suffix(".csv"), {k: np.asarray(v) for k, v in rows.items()})
    return [out, csv]
