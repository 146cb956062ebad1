"""Resolve references to re-exported uavisac names to where the object is defined.

The API reference documents each object once, in its defining module
(``uavisac.engine.montecarlo.run_montecarlo``), while docstrings and tutorials also name it
by the package that re-exports it (``uavisac.engine.run_montecarlo``). On a missing
``uavisac.*`` reference, this handler imports the name, finds the object's defining module
and qualified name, and resolves the reference to that. Names that do not import stay
missing (and fail the build, since the site is built nitpicky).
"""

from __future__ import annotations

import importlib


def canonical_name(target: str) -> str | None:
    """The defining ``module.qualname`` of the object named ``target``, or None."""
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
            return None
        obj = getattr(obj, "py_func", obj)  # a numba dispatcher: its Python function
        module = getattr(obj, "__module__", None)
        qualname = getattr(obj, "__qualname__", None)
        if isinstance(obj, type(importlib)):
            return obj.__name__
        if not module or not qualname:
            return None
        return f"{module}.{qualname}"
    return None


def resolve(app, env, node, contnode):
    if node.get("refdomain") != "py":
        return None
    target = node.get("reftarget", "")
    if not target.startswith("uavisac."):
        return None
    name = canonical_name(target)
    if name is None or name == target:
        return None
    domain = env.get_domain("py")
    return domain.resolve_xref(env, node.get("refdoc", ""), app.builder, node["reftype"], name,
                               node, contnode)


def setup(app):
    app.connect("missing-reference", resolve)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
