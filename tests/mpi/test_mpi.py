"""OpenMDAO under MPI (theory 16.2): the two-point rotor design and an eight-case parallel
DOE, run by ``mpiexec -n 2``, equal the serial runs.

The MPI stack is the ``mpi`` extra plus an MPI library and PETSc (see docs/parallel.md;
``.ci/run`` installs it). Where it is missing the test is skipped with the reason, except in CI
(``CI`` set), where a missing stack is a failure: CI must run these."""

import importlib.util
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from . import problems

ROOT = Path(__file__).resolve().parents[2]


def _missing():
    why = [m for m in ("mpi4py", "petsc4py") if importlib.util.find_spec(m) is None]
    if shutil.which("mpiexec") is None:
        why.append("mpiexec")
    return why


def _mpiexec(n, args, cwd, timeout=1200):
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               OMPI_MCA_rmaps_base_oversubscribe="1",
               OMPI_MCA_btl_vader_single_copy_mechanism="none",
               PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    env.pop("PYTEST_XDIST_WORKER", None)
    return subprocess.run(["mpiexec", "-n", str(n), sys.executable, *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=timeout,
                          stdin=subprocess.DEVNULL)


@pytest.fixture(scope="module")
def under_mpi(tmp_path_factory):
    missing = _missing()
    if missing:
        msg = f"MPI stack not installed ({', '.join(missing)}): pip install '.[mpi]', see docs"
        if os.environ.get("CI"):
            pytest.fail(msg)
        pytest.skip(msg)
    folder = tmp_path_factory.mktemp("mpi")
    out = folder / "out.json"
    p = _mpiexec(2, ["-m", "tests.mpi.problems", str(out)], cwd=ROOT)
    assert p.returncode == 0 and out.exists(), (p.stdout[-3000:], p.stderr[-5000:])
    return json.loads(out.read_text())


@pytest.mark.slow
def test_two_point_design_under_mpi_equals_serial(under_mpi):
    assert under_mpi["size"] == 2
    serial = problems.multipoint()
    par = under_mpi["multipoint"]
    for group in ("values", "totals"):
        assert set(par[group]) == set(serial[group])
        for k, v in serial[group].items():
            assert abs(par[group][k] - v) <= 1e-12 * max(abs(v), 1e-300), (k, par[group][k], v)
    assert any(abs(v) > 1e-6 for v in serial["totals"].values())


@pytest.mark.slow
def test_parallel_doe_records_every_case_once_and_equals_serial(under_mpi, tmp_path):
    assert len(under_mpi["sweep_files"]) == 2  # one recorder file per rank
    par = under_mpi["sweep"]
    assert sorted(p for p, _ in par) == sorted(problems.PITCHES.tolist())  # each once
    problems.sweep(recorder=str(tmp_path / "serial.sql"))
    serial = dict(problems.read_sweep([str(tmp_path / "serial.sql")]))
    assert len(serial) == 8
    for p, ct in par:
        assert abs(ct - serial[p]) <= 1e-12 * abs(serial[p]), (p, ct, serial[p])
    assert np.ptp(list(serial.values())) > 1e-3  # the sweep changes what it records
