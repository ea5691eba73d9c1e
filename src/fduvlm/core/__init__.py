"""Pure-JAX physics core of fduvlm (no OpenMDAO, casadi, plotting or file I/O)."""

from .._blas import limit_lapack_threads as _limit_lapack_threads
from .._jaxsetup import configure as _configure

_configure()
_limit_lapack_threads()  # one OpenBLAS thread behind JAX's CPU LAPACK (theory 3.8e)
