#!/usr/bin/env bash
# The MPI stack of fduvlm's multipoint and DOE runs (docs/parallel.md), into the active Python
# environment, on Debian 12 (tested) as root: Open MPI and PETSc from the distribution,
# petsc4py built against that PETSc (PyPI ships petsc4py as source only), mpi4py from its
# wheel (it loads the system's Open MPI at run time). Measured here (Debian 12): apt 37 s,
# petsc4py build about 4-5 min on 2 cores (cached by pip afterwards), mpi4py seconds.
set -euo pipefail
if ! dpkg -s libpetsc-real-dev >/dev/null 2>&1 || ! command -v mpiexec >/dev/null 2>&1; then
  apt-get update -q >/dev/null
  apt-get install -y --no-install-recommends libpetsc-real-dev openmpi-bin >/dev/null
fi
export PETSC_DIR="${PETSC_DIR:-/usr/lib/petsc}"
# petsc4py must match the PETSc it is built against (Debian 12: 3.18)
if [ -z "${PETSC_VERSION:-}" ]; then
  H="$PETSC_DIR/include/petscversion.h"
  v() { awk -v k="PETSC_VERSION_$1" '$1 == "#define" && $2 == k {print $3}' "$H"; }
  PETSC_VERSION="$(v MAJOR).$(v MINOR).*"
fi
CONSTRAINTS="$(mktemp)"
trap 'rm -f "$CONSTRAINTS"' EXIT
# petsc4py 3.18's build script predates setuptools 70's distutils (its rpath hook fails there)
echo "setuptools<70" >"$CONSTRAINTS"
# pip >= 25.3 no longer applies PIP_CONSTRAINT to isolated builds: it takes --build-constraint
# (pip 26.3 built petsc4py with setuptools 80 and failed); older pips take PIP_CONSTRAINT
BUILD=()
if python -m pip install --help 2>/dev/null | grep -q -- '--build-constraint'; then
  BUILD=(--build-constraint "$CONSTRAINTS")
fi
NUMPY_INCLUDE="$(python -c 'import numpy; print(numpy.get_include())')"
PIP_CONSTRAINT="$CONSTRAINTS" CFLAGS="-I$NUMPY_INCLUDE ${CFLAGS:-}" \
  python -m pip install "${BUILD[@]}" "petsc4py==$PETSC_VERSION" "mpi4py>=4"
python -c "import petsc4py, mpi4py; petsc4py.init(); print('petsc4py', petsc4py.__version__, 'mpi4py', mpi4py.__version__)"
