"""The two-point rotor problem of tests/mpi (theory 16.2), serial against ``mpiexec -n 2``:
wall time of the first run_model + compute_totals (setup, compilation or its cache, solve)
and of repeated ones (best of ``REPEAT``, the pitch changed each time so every stage
recomputes), side by side in one run. The serial run goes first, so both read the same
persistent compilation cache; its numbers are printed with the MPI ones and their ratio.

Run: python benchmarks/bench_mpi.py        (needs the MPI stack: scripts/install_mpi.sh)
"""

import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
REPEAT = 5


def measure(comm=None):
    import openmdao.api as om
    from tests.mpi import problems as pr

    from fduvlm.openmdao import MultipointGroup

    t0 = time.perf_counter()
    prob = om.Problem(comm=comm, reports=False)
    prob.model.add_subsystem("mp", MultipointGroup(points=pr.points(), shared=pr.SHARED,
                                                   combine=("CP_mean", "CT_mean"),
                                                   weights=pr.WEIGHTS), promotes=["*"])
    prob.setup(mode="rev")
    prob.set_val("pitch", 0.7)
    prob.run_model()
    prob.compute_totals(of=pr.OF, wrt=pr.WRT)
    first = time.perf_counter() - t0
    best = float("inf")
    for i in range(REPEAT):
        prob.set_val("pitch", 0.7 + 1e-3 * (i + 1))
        t0 = time.perf_counter()
        prob.run_model()
        prob.compute_totals(of=pr.OF, wrt=pr.WRT)
        best = min(best, time.perf_counter() - t0)
    return {"first_s": first, "repeat_s": best,
            "CP_weighted": float(prob.get_val("CP_mean_weighted", get_remote=True)[0])}


def main():
    if len(sys.argv) > 1 and sys.argv[1] == "--worker":
        from mpi4py import MPI

        out = measure(MPI.COMM_WORLD)
        if MPI.COMM_WORLD.rank == 0:
            print("RESULT " + json.dumps(out))
        return
    serial = measure()
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    t0 = time.perf_counter()
    p = subprocess.run(["mpiexec", "-n", "2", sys.executable, __file__, "--worker"], env=env,
                       capture_output=True, text=True, cwd=ROOT)
    launch = time.perf_counter() - t0
    if p.returncode:
        raise SystemExit(p.stderr[-3000:])
    par = json.loads([x for x in p.stdout.splitlines() if x.startswith("RESULT ")][-1][7:])
    print(f"{os.cpu_count()} CPU cores; two-point rotor (1 x 3 panels per blade, N = 1, 8 rows)")
    print(f"{'':38s} {'serial':>9s} {'mpiexec -n 2':>13s} {'ratio':>6s}")
    for k, label in (("first_s", "first run_model + totals (s)"),
                     ("repeat_s", "repeated run_model + totals (s)")):
        print(f"{label:38s} {serial[k]:9.3f} {par[k]:13.3f} {serial[k] / par[k]:6.2f}x")
    print(f"{'whole mpiexec command (s)':38s} {'':9s} {launch:13.3f}")
    print(f"CP_weighted serial {serial['CP_weighted']!r}, MPI {par['CP_weighted']!r}")


if __name__ == "__main__":
    main()
