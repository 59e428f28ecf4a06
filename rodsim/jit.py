"""How the project's numba kernels are compiled."""

import functools

import numba

#: ``numba.njit`` with the project's options: cached on disk; without the C-callback wrapper
#: numba builds by default for each compiled signature (for first-class function use, which no
#: kernel has; about 6% of the LLVM IR a first ``rodvision analyze`` compiles); and with numpy's
#: error model (a float division by zero gives inf or nan, as in numpy, instead of raising
#: ZeroDivisionError, which no kernel relies on): without the check and exception path at each
#: division, a first ``rodvision analyze`` compiled 18.3 s of CPU instead of 20.1 s (one pair of
#: runs of ``benchmarks/cold_start.py``). Use as ``@kernel`` or ``@kernel(fastmath=...)``.
kernel = functools.partial(numba.njit, cache=True, no_cfunc_wrapper=True, error_model="numpy")

#: :data:`kernel` for small kernels that only other kernels call: without the CPython wrapper
#: (the code that unboxes Python arguments and boxes the result), about half the compiling of a
#: small kernel; such a kernel cannot be called from Python. The numba implementations it calls
#: (``min``, ``max``, ``np.empty``...) compile once more for it, under its options: it saves
#: compiling only in kernels that call none.
inner_kernel = functools.partial(kernel, no_cpython_wrapper=True)
