import json
import subprocess
import sys

from fduvlm.cli import main
from fduvlm.core.wake import family_names

CASE = """
name = "cli test wing"
[flow]
velocity = [2.0, 0.0, 0.0]
density = 1.2
[surface]
kind = "wing"
span = 3.0
chord = 0.5
alpha_deg = 3.0
panels_chordwise = 2
panels_spanwise = 4
spacing = "cosine"
[motion]
kind = "plunge_pitch"
plunge_amplitude = 0.05
pitch_amplitude = 2.0
phase_deg = 90.0
omega = 4.0
pivot = 0.3
[wake]
rows = 12
steps_per_period = 12
[solver]
harmonics = 2
"""

KEYS = {"method", "harmonics", "omega", "time", "coefficients", "mean", "fourier", "mesh",
        "circulation", "wall_time_s"}


def test_run_writes_results_plots_and_vtk(tmp_path, capsys):
    p = tmp_path / "case.toml"
    p.write_text(CASE)
    out = tmp_path / "out"
    assert main(["run", str(p), "-o", str(out)]) == 0
    r = json.loads((out / "results.json").read_text())
    assert KEYS <= set(r)
    assert r["method"] == "frequency" and r["harmonics"] == 2
    assert len(r["time"]) == 5
    for k in ("CL", "CD", "CY", "Cm"):
        assert len(r["coefficients"][k]) == 5 and len(r["fourier"][k]) == 5
        assert abs(r["fourier"][k][0] - r["mean"][k]) < 1e-12
    assert r["mesh"] == {"panels_chordwise": 2, "panels_spanwise": 4, "wake_rows": 12,
                         "surfaces": 1, "dt": r["mesh"]["dt"]}
    assert len(r["circulation"]["trailing_edge"]) == 5
    assert len(r["circulation"]["trailing_edge"][0]) == 4
    assert set(r["wall_time_s"]) == {"total", "compile", "solve"}
    assert r["wall_time_s"]["total"] >= r["wall_time_s"]["compile"] >= 0
    from matplotlib.image import imread

    for name in ("coefficients.png", "circulation.png"):  # a drawn picture, not a blank one
        img = imread(out / name)
        assert img.shape[0] > 300 and img.shape[1] > 600
        assert (img[..., :3] < 0.5).mean() > 0.005, name  # lines, text and marks on white
    assert len(list((out / "vtk").glob("bound_*.vtu"))) == 5
    assert len(list((out / "vtk").glob("wake_*.vtu"))) == 5
    import meshio

    m = meshio.read(out / "vtk" / "wake_002.vtu")
    assert m.cells[0].data.shape == (12 * 4, 4)
    assert "circulation" in m.cell_data
    text = capsys.readouterr().out
    assert "CL" in text and "results.json" in text


def test_bad_case_file_gives_error_and_exit_code(tmp_path, capsys):
    p = tmp_path / "bad.toml"
    p.write_text(CASE.replace("harmonics = 2", "harmonics = -1"))
    assert main(["run", str(p), "-o", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "solver.harmonics" in err and "-1" in err
    assert not (tmp_path / "o" / "results.json").exists()


def test_example_list_and_console_script(tmp_path):
    assert main(["example"]) == 0
    r = subprocess.run([sys.executable, "-m", "fduvlm.cli", "example", "nope"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "example" in r.stderr and "plunging_wing" in r.stderr


def test_force_free_and_time_marching_case_files(tmp_path):
    base = CASE.replace('[solver]\nharmonics = 2', '[solver]\nharmonics = 1')
    ff = base.replace('[wake]\nrows = 12', '[wake]\nmodel = "force-free"\nrows = 12\n'
                      'control_points = 4\ncontrol_points_span = 2\nmax_iterations = 2')
    p = tmp_path / "ff.toml"
    p.write_text(ff)
    assert main(["run", str(p), "-o", str(tmp_path / "ff"), "--no-vtk", "--no-plots"]) == 0
    r = json.loads((tmp_path / "ff" / "results.json").read_text())
    w = r["wake"]
    assert w["objective_final"] <= w["objective_initial"]
    assert {"objective_initial", "objective_final", "iterations", "converged",
            "control_points"} <= set(w)
    # an unsteady wing: one shed-phase harmonic by default, its c parts free (theory 13.8)
    assert set(w["control_points"]) == set(family_names("cartesian", 1))
    assert set(w["free"]) == {"Dx", "Dy", "Dz", "cx", "cy", "cz", "cx_c1", "cx_s1", "cy_c1",
                              "cy_s1", "cz_c1", "cz_s1"}
    tm = base.replace('[solver]\n', '[solver]\nmethod = "time-marching"\nperiods = 2\n')
    p = tmp_path / "tm.toml"
    p.write_text(tm)
    assert main(["run", str(p), "-o", str(tmp_path / "tm"), "--no-plots"]) == 0
    r = json.loads((tmp_path / "tm" / "results.json").read_text())
    assert r["method"] == "time-marching" and r["periods"] == 2
    assert len(r["time"]) == 12 and len(r["fourier"]["CL"]) == 3
    assert len(list((tmp_path / "tm" / "vtk").glob("wake_*.vtu"))) == 12


def test_rerun_replaces_one_run_as_a_whole_and_keeps_other_files(tmp_path, capsys):
    """A rerun with fewer instances and no VTK leaves no file of the earlier run; unrelated
    files stay; results.json follows the umask (0644 here); an output path that is a file is
    an error with exit status 2 and nothing is written (issue 16)."""
    import os
    import stat

    p = tmp_path / "case.toml"
    p.write_text(CASE)
    out = tmp_path / "out"
    assert main(["run", str(p), "-o", str(out), "-q"]) == 0
    assert len(list((out / "vtk").glob("wake_*.vtu"))) == 5
    (out / "notes.txt").write_text("mine")
    p.write_text(CASE.replace("harmonics = 2", "harmonics = 1"))
    old = os.umask(0o022)
    try:
        assert main(["run", str(p), "-o", str(out), "-q", "--no-vtk"]) == 0
    finally:
        os.umask(old)
    assert not (out / "vtk").exists()
    assert (out / "notes.txt").read_text() == "mine"
    assert len(json.loads((out / "results.json").read_text())["time"]) == 3
    assert stat.S_IMODE((out / "results.json").stat().st_mode) == 0o644
    assert not [q for q in tmp_path.iterdir() if ".partial." in q.name]
    blocked = tmp_path / "a_file"
    blocked.write_text("x")
    assert main(["run", str(p), "-o", str(blocked), "-q"]) == 2
    assert "output" in capsys.readouterr().err and blocked.read_text() == "x"


def test_quiet_prints_nothing_even_with_a_live_progress_line(tmp_path, capsys, monkeypatch):
    """--quiet silences the messages and the progress line (FDUVLM_PROGRESS=1 would draw it
    even without a terminal); without --quiet the compilation shows on the line."""
    monkeypatch.setenv("FDUVLM_PROGRESS", "1")
    p = tmp_path / "case.toml"
    p.write_text(CASE.replace("rows = 12", "rows = 11"))  # a structure not compiled yet
    assert main(["run", str(p), "-o", str(tmp_path / "q"), "--no-vtk", "--no-plots", "-q",
                 "--no-cache"]) == 0
    out = capsys.readouterr()
    assert out.out == "" and out.err == ""
    assert (tmp_path / "q" / "results.json").is_file()
    p.write_text(CASE.replace("rows = 12", "rows = 13"))
    assert main(["run", str(p), "-o", str(tmp_path / "v"), "--no-vtk", "--no-plots",
                 "--no-cache"]) == 0
    err = capsys.readouterr().err
    assert "compiling" in err and "\r" in err


def _interruptible():
    """In the child, before it starts: SIGINT delivered as in a terminal. A suite started
    in the background of a non-interactive shell runs with SIGINT ignored, which its
    children inherit (and a program started so keeps ignoring it, as the CLI does); seen in
    session 20, where both Ctrl-C tests then read exit status 0."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


def test_ctrl_c_exits_cleanly_and_leaves_no_partial_output(tmp_path):
    """SIGINT while compiling: exit status 130 with one line saying so, no traceback, and no
    file of the run (nor its temporary directory) in the output's parent (issue 16)."""
    import os
    import signal
    import time

    out = tmp_path / "o"
    env = dict(os.environ, FDUVLM_PROGRESS="0")
    p = subprocess.Popen([sys.executable, "-m", "fduvlm.cli", "example", "rotor", "--no-cache",
                          "-o", str(out)], stderr=subprocess.PIPE, stdout=subprocess.DEVNULL,
                         env=env, text=True, preexec_fn=_interruptible)
    line = p.stderr.readline()  # printed when the solve starts compiling
    assert "compiling and solving" in line, line
    time.sleep(1.0)
    p.send_signal(signal.SIGINT)
    err = p.stderr.read()
    assert p.wait(timeout=120) == 130, err
    assert "fduvlm: interrupted" in err and "Traceback" not in err, err
    assert [x.name for x in tmp_path.iterdir()] in ([], ["o"])
    assert not (out / "results.json").exists()


def test_ctrl_c_whose_interrupt_is_dropped_still_stops_the_run(tmp_path):
    """A KeyboardInterrupt raised where Python drops it (a garbage-collector callback: JAX
    registers one; CI, session 13, where the interrupted run wrote its files and exited 0)
    still ends the run with 130 before its files are moved in, and no 'Exception ignored'
    traceback is printed."""
    import os

    out = tmp_path / "o"
    script = (
        "import gc, os, signal, sys\n"
        "import fduvlm.io as fio\n"
        "from fduvlm.cli import main\n"
        "real = fio.write_results\n"
        "def cb(phase, info):  # the interrupt lands in a gc callback, as in JAX's\n"
        "    if phase == 'start':\n"
        "        os.kill(os.getpid(), signal.SIGINT)\n"
        "        for _ in range(100000): pass\n"
        "def write(*a, **k):\n"
        "    gc.callbacks.append(cb)\n"
        "    gc.collect()\n"
        "    gc.callbacks.remove(cb)\n"
        "    return real(*a, **k)\n"
        "fio.write_results = write\n"
        "sys.exit(main(['example', 'steady_wing', '--no-vtk', '--no-plots', '-o', "
        f"{str(out)!r}]))\n")
    p = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                       env=dict(os.environ, FDUVLM_PROGRESS="0"), timeout=300,
                       preexec_fn=_interruptible)
    assert p.returncode == 130, p.stderr
    assert "fduvlm: interrupted" in p.stderr and "Traceback" not in p.stderr, p.stderr
    assert not (out / "results.json").exists()
    assert [x.name for x in tmp_path.iterdir()] in ([], ["o"])


def test_disk_full_while_writing_is_reported_and_leaves_the_old_run(tmp_path, monkeypatch,
                                                                   capsys):
    """ENOSPC in the middle of writing: exit 2 with the reason, the earlier run's files in
    place untouched, no temporary directory left (issue 16)."""
    import errno
    import os

    import fduvlm.io as fio

    out = tmp_path / "o"
    assert main(["example", "steady_wing", "-o", str(out), "--no-vtk", "--no-plots"]) == 0
    before = (out / "results.json").read_bytes()

    def full(*a, **k):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(fio, "write_results", full)
    capsys.readouterr()
    assert main(["example", "steady_wing", "-o", str(out), "--no-vtk", "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert "No space left on device" in err and "nothing of this run was left" in err, err
    assert (out / "results.json").read_bytes() == before
    assert sorted(x.name for x in tmp_path.iterdir()) == ["o"]


def test_plots_draw_the_series_the_instances_and_the_circulation(tmp_path, monkeypatch,
                                                                small_plunge):
    """What the pictures hold, not their byte size: each coefficient panel draws the Fourier
    series over one period and the instance values; the circulation map shows each surface's
    bound circulation at t = 0 against the spanwise coordinate in metres, and the trailing-edge
    circulation at every instance."""
    import numpy as np

    import fduvlm.io.plots as plots
    from fduvlm import solve

    res = solve(small_plunge)
    figs = []
    monkeypatch.setattr(plots, "_save", lambda fig, path, dpi=120: figs.append(fig) or path)
    plots.plot_coefficients(res, tmp_path / "c.png")
    plots.plot_circulation(res, tmp_path / "g.png")
    coef, circ = figs
    T = res.period
    for ax, n in zip(coef.axes, ("CL", "CD", "Cm", "CPin"), strict=True):
        assert ax.get_ylabel() == n
        series, inst = ax.lines[0], ax.lines[1]
        t = np.asarray(series.get_xdata()) * T
        np.testing.assert_allclose(series.get_ydata(), res.coefficient(n, t), rtol=1e-12,
                                   atol=1e-15)
        np.testing.assert_allclose(inst.get_ydata(), res.coefficients[n], rtol=1e-12)
    mesh = circ.axes[0].collections[0]
    np.testing.assert_allclose(np.asarray(mesh.get_array()).reshape(res.surface_gamma[0][0].shape),
                               res.surface_gamma[0][0], rtol=1e-12)
    assert circ.axes[0].get_xlabel() == "y (m)"
    lines = [a for a in circ.axes if a.get_ylabel() == "Gamma_TE (m^2/s)"][0].lines
    assert len(lines) == len(res.time)
    for i, ln in enumerate(lines):
        np.testing.assert_allclose(ln.get_ydata(), res.gamma_te[i], rtol=1e-12)
        y = np.asarray(ln.get_xdata())  # strip centres in metres over the 3 m span
        assert np.all(np.diff(y) > 0) and -1.5 < y[0] < -1.0 and 1.0 < y[-1] < 1.5
        np.testing.assert_allclose(y, -y[::-1], atol=1e-12)


def test_figures_drawn_in_their_own_process_equal_those_drawn_here(tmp_path, monkeypatch,
                                                                  small_plunge):
    """The command line draws its two figures in a process of its own, which imports
    matplotlib while the solver runs and never imports JAX (issue 12): the files it writes
    equal those drawn in this process, byte for byte; where it fails (here: killed before
    the figures are sent) or is switched off, write_outputs draws the same files itself."""
    import os
    import pickle

    from fduvlm import solve
    from fduvlm.cli import write_outputs
    from fduvlm.io import plots
    from fduvlm.io.plot_process import PlotProcess

    res = solve(small_plunge)

    def jobs(d):
        d.mkdir()
        return [("coefficients", plots.coefficient_data(res), d / "coefficients.png"),
                ("circulation", plots.circulation_data(res), d / "circulation.png")]

    here = jobs(tmp_path / "here")
    plots.draw_figures(here)
    pp = PlotProcess()
    assert pp.started and pp.draw(jobs(tmp_path / "there")) and pp.wait()
    for name in ("coefficients.png", "circulation.png"):
        assert (tmp_path / "there" / name).read_bytes() == (tmp_path / "here" / name).read_bytes()

    # the drawing process imports no JAX (python -X importtime lists every module it imports)
    payload = pickle.dumps([(k, d, str(tmp_path / f"it_{k}.png")) for k, d, _ in here])
    p = subprocess.run([sys.executable, "-X", "importtime", "-m", "fduvlm.io.plot_process"],
                       input=payload, capture_output=True, timeout=300)
    assert p.returncode == 0 and p.stdout.strip() == b"ok", p.stderr[-2000:]
    imported = [ln.rsplit(b"|", 1)[-1].strip() for ln in p.stderr.splitlines()]
    assert b"matplotlib.figure" in imported
    assert not [m for m in imported if m == b"jax" or m.startswith(b"jax.")]

    broken = PlotProcess()
    broken._proc.kill()
    broken._proc.wait()
    write_outputs(res, tmp_path / "fallback", vtk=False, plotter=broken)
    monkeypatch.setenv("FDUVLM_PLOT_PROCESS", "0")
    assert not PlotProcess().started
    for name in ("coefficients.png", "circulation.png"):
        assert (tmp_path / "fallback" / name).read_bytes() == \
            (tmp_path / "here" / name).read_bytes()
    assert sorted(os.listdir(tmp_path / "fallback")) == ["circulation.png", "coefficients.png",
                                                         "results.json"]


def _results(harmonics, coefficients, extra):
    """A Results of given coefficient histories (only what summary() reads)."""
    import numpy as np

    from fduvlm.api import Results
    from fduvlm.core import harmonic

    four = {k: np.asarray(harmonic.to_fourier(np.asarray(v, float), harmonics))
            for k, v in coefficients.items()}
    return Results(name="t", method="frequency", harmonics=harmonics, omega=2.0, time=None,
                   coefficients={k: np.asarray(v, float) for k, v in coefficients.items()},
                   fourier=four, mean={k: float(v[0]) for k, v in four.items()}, force=None,
                   moment=None, gamma=None, gamma_te=None, gamma_wake=None, bound_nodes=[],
                   wake_nodes=[], surface_gamma=[], surface_wake_gamma=[], shapes=((1, 1),),
                   wake_rows=1, dt=0.1, extra=extra)


def test_summary_says_steady_and_prints_round_off_as_zero():
    """A steady wing's header names no frequency; values below 1e-10 of the largest
    coefficient print as 0 with a note, larger small values (an aliased mean, 1e-7) as
    numbers; a rotor's header gives N, the instances and its advance ratio."""
    import numpy as np

    wing = _results(0, {"CL": [0.4], "CD": [6.5e-3], "CY": [3e-17], "Cm": [-2e-9]}, {})
    text = wing.summary()
    head = text.splitlines()[0]
    assert "steady (1 instance)" in head and "omega" not in head, head
    lines = {ln.split(":")[0].strip(): ln for ln in text.splitlines()[1:]}
    assert lines["CY"].split(":")[1].split() == ["0"], text
    assert "-2.000000e-09" in lines["Cm"] and "4.000000e-01" in lines["CL"], text
    assert "round-off" in text and wing.coefficients["CY"][0] == 3e-17
    t = np.arange(5) * 2 * np.pi / 5
    rotor = _results(2, {"CT": 0.02 + 1e-15 * np.cos(t), "CQ": 0.01 + 1e-3 * np.cos(t),
                         "CP": 0.01 + 1e-3 * np.cos(t)}, {"advance_ratio": 0.2})
    text = rotor.summary()
    assert "N=2 (5 instances), omega=2 rad/s, advance ratio mu=0.2" in text.splitlines()[0]
    ct, cq = (next(ln for ln in text.splitlines() if ln.strip().startswith(k))
              for k in ("CT:", "CQ:"))
    assert ct.rstrip().endswith("amplitude 0") and "1.000000e-03" in cq, text
    assert "round-off" in text
    clean = _results(0, {"CL": [0.4], "CD": [6.5e-3]}, {})
    assert "round-off" not in clean.summary()


def test_rotor_figures_of_merit_only_in_axial_flight():
    """The figure of merit and the climb efficiency (theory 8.8) are reported for a rotor in
    hover and axial climb, not edgewise, where the hover bound FM <= 1 does not hold (it was
    reported there, FM 2.9, and warned about as unphysical)."""
    from fduvlm.api import flags, performance
    from fduvlm.cases import rotor_case

    mean = {"CT": 0.01, "CQ": 1e-3, "CP": 1e-3}
    kw = dict(radius=1.0, chord=0.1, blades=2, pitch=0.3, omega=20.0, nc=1, ns=3,
              harmonics=1, inflow="freestream")
    climb = performance(rotor_case(advance_ratio=0.2, flow="axial", **kw), mean)
    assert set(climb) == {"figure_of_merit", "climb_efficiency"}
    assert abs(climb["figure_of_merit"] - 0.01**1.5 / (2**0.5 * 1e-3)) < 1e-12
    hover = performance(rotor_case(advance_ratio=0.0, **kw).replace(harmonics=0), mean)
    assert set(hover) == {"figure_of_merit"} and flags(hover) == []
    edge = rotor_case(advance_ratio=0.2, flow="edgewise", **kw)
    assert performance(edge, {**mean, "CP": 1e-5}) == {}
    assert flags(performance(edge, {**mean, "CP": 1e-5})) == []


def test_solve_warnings_point_at_the_users_call(tmp_path):
    """A solve's warning is attributed to the caller's line (here: this file), through the
    package's frames and a context manager used as a decorator (it pointed at contextlib)."""
    import warnings

    import fduvlm as f
    from fduvlm.cases import plunging_wing_case

    case = plunging_wing_case(span=4.0, chord=1.0, amplitude=0.1, k=0.5, nc=1, ns=2,
                              harmonics=1, rows=1)
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        f.solve(case)
    short = [x for x in w if "the wake ends" in str(x.message)]
    assert short and all(x.filename == __file__ for x in short), [
        (x.filename, str(x.message)[:60]) for x in w]
    p = tmp_path / "short.toml"
    p.write_text(CASE.replace("rows = 12", "rows = 1"))
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        assert main(["run", str(p), "-o", str(tmp_path / "o"), "--no-vtk",
                     "--no-plots"]) == 0
    short = [x for x in w if "the wake ends" in str(x.message)]
    assert short and all(x.filename == __file__ for x in short), [
        (x.filename, str(x.message)[:60]) for x in w]
