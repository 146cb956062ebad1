"""The policy registry: every trajectory-design policy, built in or written by a user.

A policy is a function ``f(ctx, state, work)`` of the slot's context
(:mod:`uavisac.design.context`) that returns the designed predicted relative position
(line: a float; plane: ``(x, y)`` or ``(x, y, H)``). It is registered by the decorator
:func:`policy`::

    import uavisac

    @uavisac.policy("hold", geometry="line", doc="keep the relative position of the estimate")
    def hold(ctx, state, work):
        return ctx.xhat

The same function serves the single-trial simulator (called from Python) and the Monte Carlo
engine, which compiles it with numba into its trial loop (one compiled loop per geometry and
policy, cached on disk; the policy's source file is part of the cache stamp).

Where ``--policy`` (and a sweep's ``policy`` axis) takes a policy, it accepts

- a registered name (the built-ins: :data:`BUILTIN_POLICIES`; names registered by modules
  already imported; names of the entry-point group ``uavisac.policies`` of installed
  packages, loaded on demand);
- ``PATH.py:NAME``: the function or registered name NAME of the Python file PATH (relative
  paths from the current directory, or from a sweep spec's directory);
- ``MODULE:NAME``: the same from an importable module.

This module imports neither numba nor the solvers until a policy's kernel is needed, so that
names can be checked cheaply.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib
import importlib.util
import inspect
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from uavisac.params import ParameterError

#: The design layer's part of each geometry: the module of its built-in policies (imported
#: on first use). The geometries a policy can be registered for are its keys; each has its
#: descriptor in ``simulation.geometry`` (which checks that the two agree).
BUILTIN_MODULES: dict[str, str] = {"line": "uavisac.design.policies",
                                   "plane": "uavisac.design.plane_policies",
                                   "objects": "uavisac.design.objects_policies"}
#: The geometries a policy can be registered for.
GEOMETRIES: tuple[str, ...] = tuple(BUILTIN_MODULES)

#: The built-in policies: name -> the geometries it is registered for (by the modules of
#: ``BUILTIN_MODULES``, imported on first use).
BUILTIN_POLICIES: dict[str, tuple[str, ...]] = {
    "proposed": ("line", "plane", "objects"),
    "paper-sca": ("line",),
    "fixed-angle": ("line", "plane", "objects"),
    "right-above": ("line", "plane", "objects"),
    "receding-horizon": ("line", "plane", "objects"),
    "uniform": ("objects",),
}

#: Names of the built-in policies (kept for callers that list them).
POLICIES: tuple[str, ...] = tuple(n for n, g in BUILTIN_POLICIES.items() if g != ("objects",))
#: Built-in policies the plane geometry runs (the paper's SCA is a 1-D method).
PLANE_POLICIES: tuple[str, ...] = tuple(n for n, g in BUILTIN_POLICIES.items() if "plane" in g)
#: Built-in policies of the objects geometry (issue 18).
OBJECTS_POLICIES: tuple[str, ...] = tuple(n for n, g in BUILTIN_POLICIES.items()
                                          if "objects" in g)

#: Entry-point group through which installed packages add policies (value ``module:attr``).
ENTRY_POINT_GROUP = "uavisac.policies"


@dataclasses.dataclass(frozen=True, eq=False)
class PolicySpec:
    """A registered policy of one geometry.

    Attributes
    ----------
    name : str
        The registered name.
    geometry : str
        ``"line"`` or ``"plane"``.
    function : callable
        The kernel ``f(ctx, state, work)`` (a plain Python function, made compilable by
        numba with ``register_jitable``).
    doc : str
        One line of documentation.
    origin : str
        ``"built-in"``, the file, module or entry point it came from.
    ref : str
        What to pass to ``--policy`` to get it again (a name, ``ABSPATH.py:NAME`` or
        ``MODULE:NAME``): recorded in outputs and used by sweep workers.
    state_length : int
        Length of the per-trial ``state`` buffer (carried across slots).
    work_length : int or tuple of int
        Length of the ``work`` scratch buffer (a tuple: ``work`` is a tuple of separate
        arrays of these lengths).
    designs_altitude : bool
        Plane: the function returns ``(x, y, H)`` (else ``(x, y)``).
    reports_iterations : bool
        The function returns its solver iterations as one more (last) value, averaged in
        ``mean_design_iters``.
    options : tuple or callable
        The policy's options, passed as ``ctx.options``: a (named) tuple, or a function of
        the run's ``SystemParams`` returning one.
    source_sha256 : str
        Hash of the source file of a policy that is not built in ('' for the built-ins,
        whose sources are in the package's cache stamp).
    batch : bool
        A batch policy: ``function(ctx)`` of the contexts of all trials as arrays, returning
        the designs of all trials (run by the stepped engine, ``uavisac.engine.stepped``).
    """

    name: str
    geometry: str
    function: Callable
    doc: str
    origin: str
    ref: str
    state_length: int = 0
    work_length: int | tuple[int, ...] = 0
    designs_altitude: bool = False
    reports_iterations: bool = False
    options: Any = ()
    source_sha256: str = ""
    batch: bool = False

    @property
    def builtin(self) -> bool:
        return self.origin == "built-in"

    def options_for(self, params) -> tuple:
        """The options tuple of a run with ``params``."""
        return self.options(params) if callable(self.options) else self.options

    @property
    def ident(self) -> str:
        """A short identifier, safe in file names (the compiled loop's name)."""
        base = "".join(c if c.isalnum() else "_" for c in self.name)
        if self.builtin:
            return base
        return f"{base}_{hashlib.sha256(self.ref.encode()).hexdigest()[:10]}"


_REGISTRY: dict[tuple[str, str], PolicySpec] = {}
_LOADED: set[str] = set()
_FILES: dict[str, Any] = {}


def _one_line(fn, doc: str | None) -> str:
    if doc:
        return " ".join(doc.split())
    text = inspect.getdoc(fn) or ""
    return text.strip().splitlines()[0] if text.strip() else ""


def _source_hash(fn) -> str:
    try:
        path = inspect.getsourcefile(fn)
        return hashlib.sha256(Path(path).read_bytes()).hexdigest() if path else ""
    except (OSError, TypeError):
        return ""


def _check_length(what: str, value):
    if isinstance(value, tuple) and what == "work_length" and value:
        for v in value:
            _check_length(what, v)
        return value
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        allowed = "an integer >= 0" + (" or a tuple of them" if what == "work_length" else "")
        raise ParameterError(f"policy {what}={value!r} is not allowed; allowed: {allowed}")
    return value


def policy(name: str, geometry: str | tuple[str, ...] = "line", *, doc: str | None = None,
           state_length: int = 0, work_length: int = 0, designs_altitude: bool = False,
           reports_iterations: bool = False, options: Any = (), batch: bool = False):
    """Register the decorated function as the policy ``name`` of ``geometry``.

    Parameters
    ----------
    name : str
        The policy's name (what ``--policy`` takes). Letters, digits, ``-`` and ``_``.
    geometry : {"line", "plane"} or tuple of them
        The geometry (or geometries) whose context the function takes.
    doc : str, optional
        One line for ``uavisac policies`` (default: the docstring's first line).
    state_length : int
        Floats of the per-trial state the policy carries across slots (``state``).
    work_length : int or tuple of int
        Floats of scratch memory it needs per slot (``work``); a tuple of lengths gives a
        tuple of separate arrays (no aliasing, which lets LLVM vectorise loops over them).
    designs_altitude : bool
        Plane: the function returns ``(x, y, H)`` instead of ``(x, y)``.
    reports_iterations : bool
        The function returns its iteration count as one more, last, value.
    options : tuple or callable
        Passed as ``ctx.options`` (a tuple of numbers or a NamedTuple; or a function of the
        run's ``SystemParams`` returning one).
    batch : bool
        A batch policy ``f(ctx)`` (no ``state``, ``work``): ``ctx`` holds every field of the
        context as an array over the N trials of a run (``uavisac.engine.stepped``); it
        returns the designs, shape (N,) on the line, (N, 2) or (N, 3) in the plane. It runs
        in Python (NumPy, or PyTorch through NumPy arrays) once per slot for all trials.

    Returns
    -------
    callable
        The function itself (made compilable by numba; callable from Python as before).
    """
    geometries = (geometry,) if isinstance(geometry, str) else tuple(geometry)
    if not isinstance(name, str) or not name or not all(c.isalnum() or c in "-_"
                                                        for c in name):
        raise ParameterError(f"policy name {name!r} is not allowed; allowed: letters, "
                             "digits, '-' and '_'")
    for g in geometries:
        if g not in GEOMETRIES:
            raise ParameterError(f"policy {name!r}: geometry={g!r} is not allowed; allowed: "
                                 f"{', '.join(GEOMETRIES)}")
    state_length = _check_length("state_length", state_length)
    work_length = _check_length("work_length", work_length)
    if not isinstance(batch, bool):
        raise ParameterError(f"policy {name!r}: batch={batch!r} is not allowed; allowed: "
                             "True or False")
    if batch and (state_length or work_length or reports_iterations):
        raise ParameterError(f"policy {name!r}: a batch policy takes no state_length, "
                             "work_length or reports_iterations; allowed: batch=True alone")

    def register(fn):
        from uavisac._jit import jitable

        module = getattr(fn, "__module__", "") or ""
        builtin = module.startswith("uavisac.")
        src = "" if builtin else _source_hash(fn)
        origin = "built-in" if builtin else _FILES.get(module, module)
        ref = name if builtin else f"{origin}:{fn.__name__}" if origin.endswith(".py") else (
            f"{module}:{fn.__name__}")
        if not batch and not getattr(fn, "_uavisac_jitable", False):
            jitable(fn)
            fn._uavisac_jitable = True
        specs = list(getattr(fn, "__uavisac_policies__", ()))
        for g in geometries:
            spec = PolicySpec(name=name, geometry=g, function=fn, doc=_one_line(fn, doc),
                              origin=origin, ref=ref, state_length=state_length,
                              work_length=work_length, designs_altitude=designs_altitude,
                              reports_iterations=reports_iterations, options=options,
                              source_sha256=src, batch=batch)
            old = _REGISTRY.get((name, g))
            if builtin and name not in BUILTIN_POLICIES:  # pragma: no cover - programming
                raise RuntimeError(f"built-in policy {name!r} missing in BUILTIN_POLICIES")
            if old is not None and old.builtin and not builtin:
                raise ParameterError(f"policy name {name!r} is taken by a built-in policy; "
                                     "choose another name")
            _REGISTRY[(name, g)] = spec
            specs.append(spec)
        fn.__uavisac_policies__ = tuple(specs)
        return fn

    return register


def _load_builtins(geometry: str) -> None:
    mod = BUILTIN_MODULES[geometry]
    if mod not in _LOADED:
        importlib.import_module(mod)
        _LOADED.add(mod)


def _entry_points():
    from importlib.metadata import entry_points

    return list(entry_points(group=ENTRY_POINT_GROUP))


def _load_file(path: Path):
    """Import the Python file ``path`` once, under a stable module name."""
    key = str(path)
    for modname, p in _FILES.items():
        if p == key:
            return sys.modules[modname]
    digest = hashlib.sha256(key.encode()).hexdigest()[:12]
    # a flat name (no parent package), so that pickling by reference finds the module
    stem = "".join(c if c.isalnum() else "_" for c in path.stem)
    modname = f"uavisac_user_policy_{stem}_{digest}"
    spec = importlib.util.spec_from_file_location(modname, path)
    if spec is None or spec.loader is None:
        raise ParameterError(f"policy file {key!r} cannot be loaded; allowed: a Python file")
    module = importlib.util.module_from_spec(spec)
    _FILES[modname] = key
    sys.modules[modname] = module
    try:
        spec.loader.exec_module(module)
    except ParameterError:
        raise
    except Exception as exc:  # noqa: BLE001 - a user's file: report, do not crash
        del sys.modules[modname]
        del _FILES[modname]
        why = " ".join(str(exc).split())[:200]
        raise ParameterError(f"policy file {key!r} failed to import ({type(exc).__name__}: "
                             f"{why})") from None
    return module


def _from_object(obj, what: str, geometry: str) -> PolicySpec:
    specs = getattr(obj, "__uavisac_policies__", None)
    if not specs:
        raise ParameterError(f"policy {what!r} is not a policy; decorate the function with "
                             "@uavisac.policy(NAME, geometry=...)")
    for s in specs:
        if s.geometry == geometry:
            return s
    have = ", ".join(s.geometry for s in specs)
    raise ParameterError(f"policy {what!r} is not available in the {geometry} geometry; it "
                         f"is registered for: {have}")


def _policy_path(left: str, base_dir) -> Path:
    """The absolute path of a policy file ``left`` (relative: from ``base_dir``, else the
    current directory)."""
    path = Path(left).expanduser()
    if not path.is_absolute() and base_dir is not None:
        path = Path(base_dir) / path
    return path.resolve()


def _import_source(left: str, base_dir):
    """The module of a policy source: the file ``left`` (``PATH.py``) or the module named
    ``left``, imported once (ParameterError if it cannot be)."""
    if left.endswith(".py"):
        path = _policy_path(left, base_dir)
        if not path.is_file():
            raise ParameterError(f"policy file {left!r} not found ({str(path)!r} is not a "
                                 "file)")
        return _load_file(path)
    try:
        return importlib.import_module(left)
    except ImportError as exc:
        raise ParameterError(f"policy module {left!r} cannot be imported ({exc})") from None


def _resolve_reference(text: str, geometry: str, base_dir: Path | None) -> PolicySpec:
    left, _, attr = text.rpartition(":")
    if not attr or not left:
        raise ParameterError(f"policy {text!r} is not of the form PATH.py:NAME or "
                             "MODULE:NAME")
    module = _import_source(left, base_dir)
    obj = getattr(module, attr, None)
    if obj is None:  # a registered name of that module
        for (n, g), s in _REGISTRY.items():
            if n == attr and g == geometry and getattr(s.function, "__module__", "") == \
                    module.__name__:
                return s
        raise ParameterError(f"policy {text!r}: {attr!r} not found in {left!r}")
    return _from_object(obj, text, geometry)


def get_policy(text: str, geometry: str = "line", base_dir: Path | str | None = None
               ) -> PolicySpec:
    """The policy that ``text`` names in ``geometry`` (a registered name, ``PATH.py:NAME`` or
    ``MODULE:NAME``; see the module docstring).

    Parameters
    ----------
    text : str
        What the user gave to ``--policy``.
    geometry : {"line", "plane"}
    base_dir : path-like, optional
        Directory that relative ``PATH.py`` references are relative to (a sweep spec's).

    Raises
    ------
    ParameterError
        For an unknown name, a file or module that cannot be loaded, a function that is not
        a policy or a policy of another geometry; one line, listing the allowed names.
    """
    if geometry not in GEOMETRIES:
        raise ParameterError(f"geometry={geometry!r} is not allowed; allowed: "
                             f"{', '.join(GEOMETRIES)}")
    if not isinstance(text, str) or not text:
        raise ParameterError(f"policy {text!r} is not allowed; allowed: a policy name, "
                             "PATH.py:NAME or MODULE:NAME")
    if ":" in text:
        return _resolve_reference(text, geometry, None if base_dir is None else Path(base_dir))
    _load_builtins(geometry)
    spec = _REGISTRY.get((text, geometry))
    if spec is None:
        for ep in _entry_points():
            if ep.name == text:
                try:
                    obj = ep.load()
                except Exception as exc:  # noqa: BLE001 - an installed package's error
                    raise ParameterError(f"policy {text!r} (entry point {ep.value!r}) failed "
                                         f"to load ({type(exc).__name__}: {exc})") from None
                return _from_object(obj, text, geometry)
    if spec is None:
        if any(n == text for n, _ in _REGISTRY) or text in BUILTIN_POLICIES:
            have = [g for (n, g) in _REGISTRY if n == text] or list(BUILTIN_POLICIES[text])
            raise ParameterError(f"policy {text!r} is not available in the {geometry} "
                                 f"geometry (it is registered for: {', '.join(have)}); "
                                 f"allowed: {', '.join(policy_names(geometry))}")
        raise ParameterError(f"unknown policy {text!r}; allowed: "
                             f"{', '.join(policy_names(geometry))}, PATH.py:NAME or "
                             "MODULE:NAME")
    return spec


def policy_ref(text: str, base_dir=None) -> str:
    """``text`` with a relative ``PATH.py`` of ``PATH.py:NAME`` made absolute (from
    ``base_dir``, else the current directory); names and ``MODULE:NAME`` unchanged. Nothing is
    imported."""
    if not isinstance(text, str) or ":" not in text:
        return text
    left, _, attr = text.rpartition(":")
    if not left.endswith(".py"):
        return text
    return f"{_policy_path(left, base_dir)}:{attr}"


def load_policies(text: str, base_dir=None) -> list[PolicySpec]:
    """Import the Python file (``PATH.py``) or module ``text`` and return the policies it
    registers (ParameterError if it cannot be imported)."""
    before = set(_REGISTRY.values())
    _import_source(text, base_dir)
    return [s for s in _REGISTRY.values() if s not in before]


def check_policy(text: str, geometry: str = "line", base_dir=None) -> str:
    """Validate ``text`` for ``geometry`` without compiling anything; returns its ``ref``."""
    return get_policy(text, geometry, base_dir).ref


def policy_names(geometry: str | None = None) -> list[str]:
    """Registered names (the built-ins first), of ``geometry`` or of any."""
    names = [n for n, g in BUILTIN_POLICIES.items() if geometry is None or geometry in g]
    for n, g in _REGISTRY:
        if (geometry is None or g == geometry) and n not in names:
            names.append(n)
    return names


def all_policies() -> list[PolicySpec]:
    """Every registered policy (built-ins, imported, and installed entry points)."""
    for g in GEOMETRIES:
        _load_builtins(g)
    out = list(_REGISTRY.values())
    seen = {(s.name, s.geometry) for s in out}
    for ep in _entry_points():
        try:
            obj = ep.load()
        except Exception:  # noqa: BLE001 - listed as broken by the caller
            continue
        for s in getattr(obj, "__uavisac_policies__", ()):
            if (s.name, s.geometry) not in seen:
                out.append(s)
                seen.add((s.name, s.geometry))
    return out


def check_plane_policy(name: str) -> None:
    """Raise ParameterError unless the plane geometry runs the policy ``name``."""
    get_policy(name, "plane")


__all__ = ["BUILTIN_POLICIES", "ENTRY_POINT_GROUP", "GEOMETRIES", "OBJECTS_POLICIES",
           "PLANE_POLICIES", "POLICIES", "PolicySpec", "all_policies", "check_plane_policy",
           "check_policy", "get_policy", "load_policies", "policy", "policy_names", "policy_ref"]
