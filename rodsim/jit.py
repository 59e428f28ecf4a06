"""How the project's numba kernels are compiled."""

import functools

import numba

#: ``numba.njit`` with the project's options: cached on disk, and without the C-callback
#: wrapper numba builds by default for each compiled signature (for first-class function use,
#: which no kernel has; about 6% of the LLVM IR a first ``rodvision analyze`` compiles). Use as
#: ``@kernel`` or ``@kernel(fastmath=...)``.
kernel = functools.partial(numba.njit, cache=True, no_cfunc_wrapper=True)
