"""The problems the MPI tests run, built the same way serially and under ``mpiexec``
(theory 16.2): a two-point rotor design and an eight-case design sweep.

Run under MPI as ``mpiexec -n 2 python -m tests.mpi.problems OUT.json``; every rank solves
its share and rank 0 writes the numbers (serially the same call gives the reference)."""

from __future__ import annotations

import json
import os
import sys

import numpy as np
import openmdao.api as om

from fduvlm import parameters as P
from fduvlm.cases import rotor_case
from fduvlm.openmdao import MultipointGroup, UVLMGroup

SHARED = (P.pitch(), P.twist())
WEIGHTS = {"slow": 3.0, "fast": 1.0}
OF = ["CP_mean_weighted", "points.slow.CT_mean", "points.fast.CT_mean"]
WRT = ["pitch", "twist"]
PITCHES = np.linspace(0.55, 0.85, 8)


def points():
    base = dict(nc=1, ns=3, harmonics=1, rows=8, blades=2)
    return {"slow": rotor_case(advance_ratio=0.25, **base).replace(core=0.05),
            "fast": rotor_case(advance_ratio=0.4, omega=12.0, **base).replace(core=0.05)}


def multipoint(comm=None):
    """Objective, constraints and reverse totals of the two-point problem."""
    prob = om.Problem(comm=comm, reports=False)
    prob.model.add_subsystem("mp", MultipointGroup(points=points(), shared=SHARED,
                                                   combine=("CP_mean", "CT_mean"),
                                                   weights=WEIGHTS), promotes=["*"])
    prob.model.add_design_var("pitch", lower=0.3, upper=1.0)
    prob.model.add_design_var("twist", lower=-0.5, upper=0.5)
    prob.model.add_objective("CP_mean_weighted")
    for name in ("slow", "fast"):
        prob.model.add_constraint(f"points.{name}.CT_mean", lower=0.0)
    prob.setup(mode="rev")
    prob.set_val("pitch", 0.7)
    prob.set_val("twist", -0.1)
    prob.run_model()
    values = {k: float(prob.get_val(k, get_remote=True)[0]) for k in OF}
    tot = prob.compute_totals(of=OF, wrt=WRT)
    totals = {f"{o}/{w}": float(np.asarray(tot[o, w]).ravel()[0]) for o in OF for w in WRT}
    return {"values": values, "totals": totals}


def sweep(comm=None, recorder=None):
    """A DOE of ``PITCHES`` over one rotor (parallel when run so under MPI): the cases each
    rank recorded, as ``{pitch: CT_mean}``."""
    case = points()["slow"]
    prob = om.Problem(comm=comm, reports=False)
    prob.model.add_subsystem("rotor", UVLMGroup(case=case, parameters=(P.pitch(),)),
                             promotes=["*"])
    prob.model.add_design_var("pitch", lower=0.3, upper=1.0)
    prob.model.add_objective("CT_mean")
    prob.driver = om.DOEDriver(om.ListGenerator([[("pitch", np.array([p]))] for p in PITCHES]))
    parallel = prob.comm.size > 1
    if parallel:
        prob.driver.options["run_parallel"] = True
        prob.driver.options["procs_per_model"] = 1
    prob.driver.add_recorder(om.SqliteRecorder(recorder))
    prob.setup()
    prob.run_driver()
    prob.cleanup()


def read_sweep(files):
    """Every recorded driver case of the recorder files (one per rank), merged:
    ``[(pitch, CT_mean), ...]`` in the order read."""
    out = []
    for f in files:
        cr = om.CaseReader(f)
        for c in cr.get_cases("driver", recurse=False):
            out.append((float(c.get_val("pitch")[0]), float(c.get_val("CT_mean")[0])))
    return out


def main(path):
    from mpi4py import MPI

    comm = MPI.COMM_WORLD
    res = {"size": comm.size, "multipoint": multipoint(comm)}
    folder = os.path.dirname(os.path.abspath(path))
    sweep(comm, os.path.join(folder, "sweep.sql"))
    comm.Barrier()
    if comm.rank == 0:
        files = sorted(os.path.join(folder, f) for f in os.listdir(folder)
                       if f.startswith("sweep.sql") and not f.endswith("_meta"))
        res["sweep_files"] = [os.path.basename(f) for f in files]
        res["sweep"] = read_sweep(files)
        with open(path, "w") as fh:
            json.dump(res, fh)


if __name__ == "__main__":
    main(sys.argv[1])
