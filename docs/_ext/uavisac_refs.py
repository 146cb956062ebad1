"""Resolve references to re-exported uavisac names to where the object is defined.

The API reference documents each object once, in its defining module
(``uavisac.engine.montecarlo.run_montecarlo``), while docstrings and tutorials also name it
by the package that re-exports it (``uavisac.engine.run_montecarlo``). On a missing
``uavisac.*`` reference, this handler imports the name, finds the object's defining module
and qualified name, and resolves the reference to that. Names that do not import stay
missing (and fail the build, since the site is built nitpicky). Data without a defining
module (a dict re-exported by another module) resolves to the documented name bound to the
same object.
"""

from __future__ import annotations

import importlib


def _lookup(target: str):
    """The object named by the dotted ``target`` (imports its module), or raise LookupError."""
    parts = target.split(".")
    for i in range(len(parts) - 1, 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        try:
            for attr in parts[i:]:
                obj = getattr(obj, attr)
        except AttributeError:
            raise LookupError(target) from None
        return obj
    raise LookupError(target)


def same_object(target: str, candidates) -> str | None:
    """The candidate name bound to the very object ``target`` names (data such as dicts,
    which carry no ``__module__``), or None."""
    try:
        obj = _lookup(target)
    except LookupError:
        return None
    last = target.rsplit(".", 1)[-1]
    for name in candidates:
        if name != target and name.rsplit(".", 1)[-1] == last:
            try:
                if _lookup(name) is obj:
                    return name
            except LookupError:
                continue
    return None


def canonical_name(target: str) -> str | None:
    """The defining ``module.qualname`` of the object named ``target``, or None."""
    try:
        obj = _lookup(target)
    except LookupError:
        return None
    obj = getattr(obj, "py_func", obj)  # a numba dispatcher: its Python function
    if isinstance(obj, type(importlib)):
        return obj.__name__
    module = getattr(obj, "__module__", None)
    qualname = getattr(obj, "__qualname__", None)
    if not module or not qualname:
        return None
    return f"{module}.{qualname}"


def resolve(app, env, node, contnode):
    if node.get("refdomain") != "py":
        return None
    target = node.get("reftarget", "")
    if not target.startswith("uavisac."):
        return None
    domain = env.get_domain("py")
    name = canonical_name(target)
    if name is None or name == target:
        name = same_object(target, domain.objects)
    if name is None or name == target:
        return None
    return domain.resolve_xref(env, node.get("refdoc", ""), app.builder, node["reftype"], name,
                               node, contnode)


def setup(app):
    app.connect("missing-reference", resolve)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
