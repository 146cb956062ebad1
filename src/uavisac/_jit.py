"""Compile-on-demand decorators: one source for NumPy callers and numba-compiled loops.

:func:`jitable` marks a pure kernel (arithmetic on floats or NumPy arrays). Called from
Python it is the plain function (works on arrays, broadcasts); referenced inside a
numba-compiled function it is compiled into it. The Monte Carlo engine and the single-trial
simulator therefore run the very same equations.
"""

from __future__ import annotations

from numba.extending import register_jitable


def jitable(fn=None, *, inline: str = "never"):
    """Mark ``fn`` as a kernel usable both from Python and from numba ``njit`` code.

    ``inline="always"`` inlines the kernel into its callers at numba-IR level, which lets
    LLVM share common subexpressions between kernels (for small, hot model functions).
    """
    if fn is None:
        return lambda f: register_jitable(inline=inline)(f)
    return register_jitable(fn)
