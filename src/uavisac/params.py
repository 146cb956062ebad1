"""System parameters of the UAV-enabled ISAC tracking system (paper Sec. II and IV).

One immutable, validated object, :class:`SystemParams`, holds every parameter under the name
used everywhere in uavisac (API, CLI ``--param NAME=VALUE``, config files, outputs). Derived
quantities (wavelength, :math:`\\beta_r`, the noise-variance scales of eq. ``measuresigma``, the
communication SNR constant and the QoS radius :math:`x_c` of (P1.k a)) are computed from it on
demand and never stored twice.

Numerical kernels (the model, the filter, the design, the Monte Carlo engine) do not take the
dataclass: they take :class:`ModelConstants`, a flat named tuple of floats produced by
:meth:`SystemParams.constants`, which works unchanged in NumPy code and in numba-compiled code.

Adding a parameter
------------------
Every parameter is declared once, by its :data:`PARAM_SPECS` entry (paper symbol, unit,
meaning, kind and the allowed range ``lo``..``hi``), plus the :class:`SystemParams` field
of the same name that holds its default. Nothing else is needed: the validation of
:meth:`SystemParams.__post_init__` (number, finite, integer for ``int`` kinds, inside
``[lo, hi]``), the "allowed" column of ``uavisac params``, ``--param NAME=VALUE``, scenario
files and sweep axes all derive from these two. An import-time check refuses a field
without an entry (or an entry without a field). Only rules that couple several parameters
(e.g. the QoS threshold must be achievable at the altitude) are written out in
``__post_init__``.

The bounds are physical: wide enough for every sensible study, narrow enough that no
kernel over- or underflows (``1e300`` or ``1e-300`` are refused); each bound is tested
with the other parameters at their defaults (``tests/test_hostile_params.py``).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import numbers
from collections.abc import Mapping
from typing import Any, NamedTuple

#: Speed of light used by the paper, m/s. The paper's altitude H~ = 40.25 m depends on it.
SPEED_OF_LIGHT_MPS = 3e8




class ParameterError(ValueError):
    """A parameter has a value outside its allowed range, or a name that does not exist.

    The message names the parameter, its value and what is allowed.
    """


def check_alpha(alpha) -> float:
    """The position weight α given apart from :class:`SystemParams` (the ``alpha=`` argument
    of the SP1 solver and of the steady state), checked.

    Parameters
    ----------
    alpha : real number
        Weight of the position bound (1 − α weighs velocity), dimensionless: a Python or
        NumPy real, not a bool, in [0, 1].

    Returns
    -------
    float

    Raises
    ------
    ParameterError
        Naming ``alpha``, its value and the allowed range.
    """
    if isinstance(alpha, bool) or not isinstance(alpha, numbers.Real):
        raise ParameterError(f"parameter alpha={alpha!r} is not a number; allowed: [0, 1]")
    a = float(alpha)
    if not (math.isfinite(a) and 0.0 <= a <= 1.0):
        raise ParameterError(f"parameter alpha={alpha!r} out of range; allowed: [0, 1]")
    return a


def qos_radius_from_gain(snr_const_m2, qos_gain, altitude_m):
    """QoS radius x_c = (snr_const_m2 / qos_gain − H²)^(1/2) of (P1.k a).

    The one source of x_c: :attr:`uavisac.params.SystemParams.qos_radius_m` calls it here
    (this module imports nothing of the package), and :mod:`uavisac.model.communication`
    registers the same function as the compiled kernel of the plane's per-altitude radius
    (``math`` only, which numba compiles).

    Parameters
    ----------
    snr_const_m2 : float
        Communication SNR constant P_A N_t λ² / (16 π² σ_C²), m² (SNR = this / d²).
    qos_gain : float
        2^γ_C − 1 for the rate threshold γ_C (bps/Hz).
    altitude_m : float
        UAV altitude H, m.

    Returns
    -------
    float
        x_c in m: +inf for qos_gain <= 0, nan if the threshold cannot be met at this
        altitude, 0 for a relative excess below 1e-12 (rounding at x_c = 0).
    """
    if not qos_gain > 0.0:
        return math.inf
    r2 = snr_const_m2 / qos_gain - altitude_m**2
    if r2 < 0.0:
        return 0.0 if r2 > -1e-12 * altitude_m**2 else math.nan
    return math.sqrt(r2)


def check_names(names, known, what: str, allowed: str | None = None) -> None:
    """Raise :class:`ParameterError` for the first name not in ``known``.

    The message reads ``unknown {what} {name!r}; did you mean {closest!r}? (known: ...)``,
    with ``allowed`` in place of the list of known names when given.
    """
    known = tuple(known)
    for name in names:
        if name not in known:
            close = difflib.get_close_matches(name, known, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            tail = allowed if allowed is not None else f"known: {', '.join(known)}"
            raise ParameterError(f"unknown {what} {name!r}{hint} ({tail})")


@dataclasses.dataclass(frozen=True)
class ParamSpec:
    """Declaration of one parameter: paper symbol, unit, meaning, kind and allowed range.

    Attributes
    ----------
    symbol, unit, meaning : str
        Documentation (``uavisac params``).
    kind : type
        ``float`` or ``int``.
    lo, hi : float
        Allowed closed range ``[lo, hi]`` (in ``unit``).
    """

    symbol: str
    unit: str
    meaning: str
    kind: type = float
    lo: float = -math.inf
    hi: float = math.inf

    def allowed(self) -> str:
        """The allowed values as text, e.g. ``[1, 10000]`` or ``integer in [1, 1024]``."""
        rng = f"[{self.lo:g}, {self.hi:g}]"
        return f"integer in {rng}" if self.kind is int else rng

    def check(self, name: str, value: Any) -> float | int:
        """``value`` converted to the kind; :class:`ParameterError` if not allowed."""
        what = "integer" if self.kind is int else "real number"
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ParameterError(f"parameter {name}={value!r} is not a number; allowed: a "
                                 f"finite {what} in [{self.lo:g}, {self.hi:g}]")
        try:
            finite = math.isfinite(value)
        except OverflowError:  # an int beyond the float range
            finite = False
        if not finite:
            raise ParameterError(f"parameter {name}={value!r} is not finite; allowed: finite, "
                                 f"{self.allowed()}")
        if self.kind is int and float(value) != int(value):
            raise ParameterError(f"parameter {name}={value!r} is not an integer; allowed: "
                                 f"{self.allowed()}")
        if not self.lo <= value <= self.hi:
            raise ParameterError(f"parameter {name}={value!r} out of range; allowed: "
                                 f"{self.allowed()}" + (f" {self.unit}" if self.unit != "1"
                                                        else ""))
        return int(value) if self.kind is int else float(value)


#: Declaration of every field of :class:`SystemParams` (see "Adding a parameter" above).
PARAM_SPECS: dict[str, ParamSpec] = {
    "tx_power_dbm": ParamSpec("P_A", "dBm", "UAV transmit power", lo=-30.0, hi=70.0),
    "n_symbols": ParamSpec("N_sym", "1", "symbols received per time slot", int,
                           lo=1, hi=1e8),
    "slot_s": ParamSpec("ΔT", "s", "time-slot length", lo=1e-3, hi=10.0),
    "carrier_hz": ParamSpec("f_c", "Hz", "carrier frequency (λ = c / f_c)",
                            lo=1e8, hi=3e11),
    "radar_noise_dbm": ParamSpec("σ²", "dBm", "radar receiver noise power",
                                 lo=-150.0, hi=0.0),
    "comm_noise_dbm": ParamSpec("σ_C²", "dBm", "communication receiver noise power",
                                lo=-150.0, hi=0.0),
    "rate_threshold_bps_hz": ParamSpec("γ_C", "bps/Hz", "communication QoS rate threshold",
                                       lo=0.0, hi=100.0),
    "process_noise": ParamSpec("q̃", "m²/s³", "process-noise intensity of the CV model",
                               lo=0.0, hi=1e5),
    "rcs_m2": ParamSpec("ε", "m²", "radar cross section of the object", lo=1e-4, hi=1e4),
    "n_tx": ParamSpec("N_t", "1", "number of transmit antennas (ULA)", int, lo=1, hi=1024),
    "n_rx": ParamSpec("N_r", "1", "number of receive antennas (ULA)", int, lo=1, hi=1024),
    "a1": ParamSpec("a_1", "rad", "elevation-measurement constant of eq. measuresigma",
                    lo=1e-3, hi=1e3),
    "a2": ParamSpec("a_2", "s", "delay-measurement constant of eq. measuresigma",
                    lo=1e-12, hi=1e-3),
    "a3": ParamSpec("a_3", "Hz", "Doppler-measurement constant of eq. measuresigma",
                    lo=1e-2, hi=1e6),
    "altitude_m": ParamSpec("H", "m", "UAV flying altitude above the object's path",
                            lo=1.0, hi=1e4),
    "alpha": ParamSpec("α", "1", "weight of the position bound (1 - α weighs velocity)",
                       lo=0.0, hi=1.0),
    "max_speed_mps": ParamSpec(
        "v_A,max", "m/s", "maximum UAV speed (not in the paper; 30 m/s chosen, see docs)",
        lo=0.1, hi=1000.0,
    ),
    "a4": ParamSpec("a_4", "rad", "azimuth-measurement constant (plane geometry, UPA; "
                    "1e12: practically no azimuth, the line geometry's array)",
                    lo=1e-3, hi=1e12),
    "min_altitude_m": ParamSpec("H_min", "m", "lowest UAV altitude when climbing is allowed",
                                lo=1.0, hi=1e4),
    "max_altitude_m": ParamSpec("H_max", "m", "highest UAV altitude when climbing is allowed",
                                lo=1.0, hi=1e4),
    "max_climb_mps": ParamSpec(
        "v_z,max", "m/s", "maximum UAV vertical speed (plane geometry; 0 = fixed altitude)",
        lo=0.0, hi=1000.0,
    ),
    "horizon_slots": ParamSpec(
        "K", "1", "slots planned ahead by the receding-horizon policy (not in the paper)", int,
        lo=1, hi=50,
    ),
    "horizon_hold_slots": ParamSpec(
        "L", "1", "slots the receding-horizon plan's last position is held in its cost "
        "(terminal cost; not in the paper)", int, lo=0, hi=200,
    ),
}


class ModelConstants(NamedTuple):
    """Flat float constants used by the numerical kernels (NumPy and numba alike).

    Attributes
    ----------
    altitude_m : float
        UAV altitude H, m.
    carrier_hz : float
        Carrier frequency f_c, Hz.
    c_mps : float
        Speed of light c, m/s.
    var_scale_1 : float
        sigma_1^2 = var_scale_1 * d^6 / H^2, rad^2 m^-6 m^2 (eq. ``predMeaNoiVar``).
    var_scale_2 : float
        sigma_2^2 = var_scale_2 * d^4, s^2 m^-4.
    var_scale_3 : float
        sigma_3^2 = var_scale_3 * d^4, Hz^2 m^-4.
    snr_const_m2 : float
        Communication SNR = snr_const_m2 / d^2, m^2.
    qos_radius_m : float
        Largest ``|x|`` meeting the rate threshold, x_c of (P1.k a), m (inf when unconstrained).
    slot_s : float
        Slot length ΔT, s.
    process_noise : float
        Process-noise intensity q~.
    max_speed_mps : float
        Maximum UAV speed, m/s.
    alpha : float
        Weight of the position bound.
    var_scale_4 : float
        Plane geometry: sigma_theta^2 = var_scale_4 * d^6 / rho^2 (azimuth), rad^2 m^-4.
    qos_gain : float
        2^γ_C − 1: the QoS region at altitude H is d² <= snr_const_m2 / qos_gain
        (0 when unconstrained).
    min_altitude_m, max_altitude_m : float
        Altitude limits H_min, H_max, m (used when max_climb_mps > 0).
    max_climb_mps : float
        Maximum vertical speed v_z,max, m/s (0: fixed altitude).

    Policy parameters (``horizon_slots``, ...) are not model constants: a policy receives
    them as its options (``ctx.options``, e.g. ``design.receding.RecedingOptions``).
    """

    altitude_m: float
    carrier_hz: float
    c_mps: float
    var_scale_1: float
    var_scale_2: float
    var_scale_3: float
    snr_const_m2: float
    qos_radius_m: float
    slot_s: float
    process_noise: float
    max_speed_mps: float
    alpha: float
    var_scale_4: float
    qos_gain: float
    min_altitude_m: float
    max_altitude_m: float
    max_climb_mps: float


#: The fields of :class:`ModelConstants` that only the plane geometry's kernels read.
PLANE_ONLY_FIELDS = ("var_scale_4", "qos_gain", "min_altitude_m", "max_altitude_m",
                     "max_climb_mps")

LineConstants = NamedTuple("LineConstants", [(f, float) for f in ModelConstants._fields
                                             if f not in PLANE_ONLY_FIELDS])
LineConstants.__doc__ = """The fields of :class:`ModelConstants` that the line geometry's
kernels read (all but :data:`PLANE_ONLY_FIELDS`), with the same names, meanings and values
(:meth:`SystemParams.line_constants`).

The line geometry's runs (``simulation.setup.prepare_run``: ``simulate``, the engine) pass
this shorter tuple: a named tuple is copied into every kernel call that is not inlined, and
the plane's five extra fields made the line's trial-step measurably slower
(``docs/benchmarks.md``, entry 2026-12-13). Attributes: as :class:`ModelConstants`.
"""


def dbm_to_w(p_dbm: float) -> float:
    """Convert a power in dBm to watts."""
    return 10.0 ** ((p_dbm - 30.0) / 10.0)


@dataclasses.dataclass(frozen=True)
class SystemParams:
    """Validated, immutable system parameters with the paper's defaults (Sec. IV).

    Parameters
    ----------
    tx_power_dbm : float
        Transmit power P_A, dBm (default 40).
    n_symbols : int
        Symbols per slot N_sym (default 10000).
    slot_s : float
        Slot length ΔT, s (default 0.2).
    carrier_hz : float
        Carrier frequency f_c, Hz (default 30e9, λ = 0.01 m).
    radar_noise_dbm, comm_noise_dbm : float
        Noise powers σ², σ_C², dBm (default -80 each).
    rate_threshold_bps_hz : float
        QoS threshold γ_C, bps/Hz (default 11). Must not exceed the rate right above the object.
    process_noise : float
        Process-noise intensity q~ (default 5).
    rcs_m2 : float
        Radar cross section ε, m² (default 100).
    n_tx, n_rx : int
        Antenna counts N_t, N_r (default 32 each).
    a1, a2, a3 : float
        Measurement constants of eq. ``measuresigma`` (defaults 1, 1.2e-7, 600).
    altitude_m : float
        Altitude H, m (default 50).
    alpha : float
        Weighting factor α in [0, 1] (default 0.5).
    max_speed_mps : float
        Maximum UAV speed v_A,max, m/s. Not given in the paper; the default 30 m/s is three
        times the reference object speed of 10 m/s and reproduces the paper's
        Tr(M_p) ≈ 1.014 at n = 40.
    a4 : float
        Azimuth-measurement constant of the plane geometry's planar array, rad (default 1,
        the counterpart of a1): σ_θ² = a4² d⁶ / (K ρ²). Not in the paper (footnote 1).
    min_altitude_m, max_altitude_m : float
        Altitude limits of the plane geometry when climbing is allowed, m (defaults 10, 300).
    max_climb_mps : float
        Maximum vertical speed, m/s (default 0: the altitude stays at ``altitude_m``). When
        > 0, ``altitude_m`` is the initial altitude and must lie in
        [min_altitude_m, max_altitude_m].
    horizon_slots : int
        Slots K planned ahead by the ``receding-horizon`` policy, in [1, 50] (default 4; not
        in the paper).
    horizon_hold_slots : int
        Slots L after the K planned ones during which the plan's last relative position is
        held in the plan's cost (a terminal cost), in [0, 200] (default 20; not in the paper).

    Raises
    ------
    ParameterError
        If any value is outside its allowed range (the message names it).
    """

    tx_power_dbm: float = 40.0
    n_symbols: int = 10000
    slot_s: float = 0.2
    carrier_hz: float = 30e9
    radar_noise_dbm: float = -80.0
    comm_noise_dbm: float = -80.0
    rate_threshold_bps_hz: float = 11.0
    process_noise: float = 5.0
    rcs_m2: float = 100.0
    n_tx: int = 32
    n_rx: int = 32
    a1: float = 1.0
    a2: float = 1.2e-7
    a3: float = 600.0
    altitude_m: float = 50.0
    alpha: float = 0.5
    max_speed_mps: float = 30.0
    a4: float = 1.0
    min_altitude_m: float = 10.0
    max_altitude_m: float = 300.0
    max_climb_mps: float = 0.0
    horizon_slots: int = 4
    horizon_hold_slots: int = 20

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):  # the declared checks (PARAM_SPECS)
            object.__setattr__(self, f.name, PARAM_SPECS[f.name].check(f.name,
                                                                       getattr(self, f.name)))
        # rules coupling several parameters (the altitude limits matter only when climbing)
        if self.max_climb_mps > 0 and self.min_altitude_m > self.max_altitude_m:
            raise ParameterError(
                f"parameter min_altitude_m={self.min_altitude_m!r} exceeds max_altitude_m="
                f"{self.max_altitude_m!r} while climbing is allowed (max_climb_mps > 0); allowed: "
                "min_altitude_m <= max_altitude_m"
            )
        if self.max_climb_mps > 0 and not (
            self.min_altitude_m <= self.altitude_m <= self.max_altitude_m
        ):
            raise ParameterError(
                f"parameter altitude_m={self.altitude_m!r} outside [min_altitude_m, "
                f"max_altitude_m] = [{self.min_altitude_m:g}, {self.max_altitude_m:g}] while "
                "climbing is allowed (max_climb_mps > 0); allowed: inside that interval"
            )
        rmax = self.max_rate_bps_hz
        if self.rate_threshold_bps_hz > rmax:
            raise ParameterError(
                f"parameter rate_threshold_bps_hz={self.rate_threshold_bps_hz!r} cannot be met "
                f"anywhere (the rate right above the object is {rmax:.6g} bps/Hz at "
                f"altitude_m={self.altitude_m:g}); allowed: [0, {rmax:.6g}]"
            )

    # ----------------------------------------------------------------- construction helpers
    @classmethod
    def names(cls) -> tuple[str, ...]:
        """Names of all parameters, in the order of the paper's table."""
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def check_names(cls, names: Any) -> None:
        """Raise :class:`ParameterError` for any unknown name, suggesting the closest."""
        check_names(names, cls.names(), "parameter")

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], base: SystemParams | None = None
                     ) -> SystemParams:
        """Build parameters from a name → value mapping on top of ``base`` (or the defaults).

        Raises
        ------
        ParameterError
            For unknown names (with the closest suggestion) or invalid values.
        """
        cls.check_names(values)
        base = base if base is not None else cls()
        return dataclasses.replace(base, **dict(values))

    def replace(self, **changes: Any) -> SystemParams:
        """Return a copy with some parameters changed (validated)."""
        return self.from_mapping(changes, base=self)

    def to_dict(self) -> dict[str, float | int]:
        """All parameters as a plain dict (names of the core table)."""
        return dataclasses.asdict(self)

    # ----------------------------------------------------------------------- derived values
    @property
    def c_mps(self) -> float:
        """Speed of light c, m/s (fixed at 3e8 as in the paper)."""
        return SPEED_OF_LIGHT_MPS

    @property
    def wavelength_m(self) -> float:
        """Carrier wavelength λ = c / f_c, m."""
        return SPEED_OF_LIGHT_MPS / self.carrier_hz

    @property
    def tx_power_w(self) -> float:
        """Transmit power P_A, W."""
        return dbm_to_w(self.tx_power_dbm)

    @property
    def radar_noise_w(self) -> float:
        """Radar noise power σ², W."""
        return dbm_to_w(self.radar_noise_dbm)

    @property
    def comm_noise_w(self) -> float:
        """Communication noise power σ_C², W."""
        return dbm_to_w(self.comm_noise_dbm)

    @property
    def beta_r(self) -> float:
        """Radar channel coefficient β_r = λ² ε / (64 π³), m⁴ (G_r = β_r / d⁴)."""
        return self.wavelength_m**2 * self.rcs_m2 / (64.0 * math.pi**3)

    @property
    def radar_snr_const(self) -> float:
        """P_A N_sym N_t N_r β_r / σ², m⁴: the common denominator of eq. ``measuresigma``."""
        return (self.tx_power_w * self.n_symbols * self.n_tx * self.n_rx * self.beta_r
                / self.radar_noise_w)

    @property
    def snr_const_m2(self) -> float:
        """Communication SNR constant P_A N_t λ² / (16 π² σ_C²), m² (SNR = this / d²)."""
        return (self.tx_power_w * self.n_tx * self.wavelength_m**2
                / (16.0 * math.pi**2 * self.comm_noise_w))

    @property
    def max_rate_bps_hz(self) -> float:
        """Rate right above the object (x = 0), the largest achievable, bps/Hz."""
        return math.log2(1.0 + self.snr_const_m2 / self.altitude_m**2)

    @property
    def qos_radius_m(self) -> float:
        """QoS radius x_c of (P1.k a): the largest ``|x|`` with rate >= γ_C, m (inf if γ_C = 0)."""
        return float(qos_radius_from_gain(self.snr_const_m2,
                                          2.0**self.rate_threshold_bps_hz - 1.0,
                                          self.altitude_m))

    def constants(self) -> ModelConstants:
        """The flat constants used by the numerical kernels."""
        k = self.radar_snr_const
        return ModelConstants(
            altitude_m=self.altitude_m,
            carrier_hz=self.carrier_hz,
            c_mps=SPEED_OF_LIGHT_MPS,
            var_scale_1=self.a1**2 / k,
            var_scale_2=self.a2**2 / k,
            var_scale_3=self.a3**2 / k,
            snr_const_m2=self.snr_const_m2,
            qos_radius_m=self.qos_radius_m,
            slot_s=self.slot_s,
            process_noise=self.process_noise,
            max_speed_mps=self.max_speed_mps,
            alpha=self.alpha,
            var_scale_4=self.a4**2 / k,
            qos_gain=2.0**self.rate_threshold_bps_hz - 1.0,
            min_altitude_m=self.min_altitude_m,
            max_altitude_m=self.max_altitude_m,
            max_climb_mps=self.max_climb_mps,
        )

    def line_constants(self) -> LineConstants:
        """The line geometry's constants (:class:`LineConstants`: the fields of
        :meth:`constants` that its kernels read)."""
        k = self.constants()
        return LineConstants(*(getattr(k, f) for f in LineConstants._fields))


def _check_declarations() -> None:
    fields = SystemParams.names()
    missing = [n for n in fields if n not in PARAM_SPECS]
    extra = [n for n in PARAM_SPECS if n not in fields]
    if missing or extra:  # pragma: no cover - a programming error, caught at import
        raise RuntimeError(f"SystemParams fields without a PARAM_SPECS entry: {missing}; "
                           f"PARAM_SPECS entries without a field: {extra}")


_check_declarations()


def parse_assignment(item: str, option: str = "--param") -> tuple[str, str]:
    """``NAME=VALUE`` split into its stripped name and value text (``option`` in messages).

    Raises
    ------
    ParameterError
        For an item without ``=`` or with an empty name.
    """
    name, eq, text = item.partition("=")
    if not eq or not name.strip():
        raise ParameterError(f"{option} {item!r} is not of the form NAME=VALUE")
    return name.strip(), text.strip()


def parse_number(name: str, text: str, kind: type = float, what: str = "parameter"
                 ) -> float | int:
    """The number ``text`` of ``name`` (an int when ``kind`` is int and it is integral)."""
    try:
        value = float(text)
    except ValueError:
        raise ParameterError(
            f"{what} {name}={text!r} is not a number; allowed: a finite real number"
        ) from None
    if kind is int and value.is_integer():
        return int(value)
    return value


def parse_param_assignments(items: list[str] | tuple[str, ...]) -> dict[str, float]:
    """Parse ``NAME=VALUE`` strings (CLI ``--param``) into a dict, checking the names.

    A name given twice with the same value is accepted, with different values refused
    (:func:`merge_sources`).

    Raises
    ------
    ParameterError
        For a malformed item, an unknown name, a value that is not a number or a name given
        twice with different values.
    """
    return merge_sources(param_sources(items))


def param_sources(items: list[str] | tuple[str, ...]) -> list[tuple[str, dict[str, Any]]]:
    """``--param NAME=VALUE`` items as sources of :func:`merge_sources` (names checked)."""
    sources = []
    for item in items:
        name, text = parse_assignment(item)
        SystemParams.check_names([name])
        sources.append((f"--param {name}={text}",
                        {name: parse_number(name, text, PARAM_SPECS[name].kind)}))
    return sources


def set_once(values: dict[str, Any], name: str, value: Any, where: str,
             origins: dict[str, str] | None = None, what: str = "parameter") -> None:
    """``values[name] = value``, refusing a second, different value for the same name.

    ``where`` names the source of ``value`` in the message (e.g. ``"--alpha"``); ``origins``
    (name -> where), when given, remembers the source of each value so that a refusal names
    both places; ``what`` names the kind of name (``"parameter"``, ``"scenario key"``).

    Raises
    ------
    ParameterError
        If ``name`` is already set to another value.
    """
    if name in values and not _same_value(values[name], value):
        first = origins.get(name, "?") if origins is not None else where
        raise ParameterError(
            f"{what} {name} is given twice with different values: {values[name]!r} "
            f"({first}) and {value!r} ({where}); give it once")
    values[name] = value
    if origins is not None:
        origins.setdefault(name, where)


def _same_value(a: Any, b: Any) -> bool:
    if isinstance(a, int | float) and isinstance(b, int | float) and not (
            isinstance(a, bool) or isinstance(b, bool)):
        return float(a) == float(b)
    return a == b


def merge_sources(*levels, what: str = "parameter") -> dict[str, Any]:
    """Values from several sources by uavisac's one precedence rule.

    Each level is a sequence of ``(where, mapping)`` sources, ``where`` naming the source in
    messages (``"--alpha"``, ``"[params] of scenario file 'a.toml'"``). A later level
    overrides an earlier one (defaults < scenario file < command line); within one level a
    name given twice (by two sources, or twice in one) with different values is refused,
    naming both places, and the same value twice is accepted.

    Returns
    -------
    dict
        name -> value.

    Raises
    ------
    ParameterError
        For a name given twice in one level with different values.
    """
    out: dict[str, Any] = {}
    for level in levels:
        seen: dict[str, Any] = {}
        origins: dict[str, str] = {}
        for where, mapping in level:
            for name, value in mapping.items():
                set_once(seen, name, value, where, origins, what)
        out.update(seen)
    return out


#: Parameters that only the plane geometry reads (the line geometry's kernels ignore them:
#: a non-default value with geometry "line" is refused, :func:`check_geometry_params`).
#: Parameters that apply to some geometries only: name -> those geometries (a non-default
#: value in another geometry is refused, :func:`check_geometry_params`).
GEOMETRY_PARAMS: dict[str, tuple[str, ...]] = {
    name: ("plane",) for name in ("a4", "min_altitude_m", "max_altitude_m", "max_climb_mps")}
PLANE_ONLY_PARAMS = tuple(n for n, g in GEOMETRY_PARAMS.items() if g == ("plane",))


def check_geometry_params(params: SystemParams | Mapping[str, Any], geometry: str,
                          where: str = "") -> None:
    """Refuse a parameter of other geometries (:data:`GEOMETRY_PARAMS`; the plane-only
    :data:`PLANE_ONLY_PARAMS`) set to other than its default (the run would silently ignore
    it). ``params``: the parameters, or a mapping of some names to values; ``where``
    prefixes the message (e.g. ``"grid point geometry=line, a4=2: "``).

    Raises
    ------
    ParameterError
        Naming the parameter, its value and the geometry.
    """
    values = params.to_dict() if isinstance(params, SystemParams) else params
    for name, geometries in GEOMETRY_PARAMS.items():
        if geometry in geometries or name not in values:
            continue
        value, default = values[name], _PARAM_DEFAULTS[name]
        if value != default:
            raise ParameterError(
                f"{where}parameter {name}={value!r} applies to the "
                f"{' and '.join(geometries)} geometry only; this run has "
                f"geometry={geometry!r} (allowed there: the default {default:g}, or set "
                f"geometry {geometries[0]})")


_PARAM_DEFAULTS = {f.name: f.default for f in dataclasses.fields(SystemParams)}
