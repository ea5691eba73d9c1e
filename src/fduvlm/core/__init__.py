"""Pure-JAX physics core of fduvlm (no OpenMDAO, casadi, plotting or file I/O)."""

from .._jaxsetup import configure as _configure

_configure()
