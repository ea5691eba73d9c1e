"""A run's two figures drawn in a process of their own (issue 12, the first answer).

Importing matplotlib took 0.43 s of the paper case's 2.8 s warm first answer and drawing the
two figures about 0.25 s more; the solver has no use for matplotlib. The command line starts
this process (``python -m fduvlm.io.plot_process``) before it imports JAX: it imports
matplotlib while the parent imports JAX and solves (two processes, two cores), then reads the
figures' data (:func:`fduvlm.io.plots.coefficient_data`, :func:`~fduvlm.io.plots.circulation_data`:
plain numpy, pickled over its stdin) and draws them while the parent writes results.json and
the VTK files. It never imports JAX.

Where the process cannot start, fails or is switched off (``FDUVLM_PLOT_PROCESS=0``), the
parent draws the same figures itself, so a run's files never depend on it; a Ctrl-C stops
both (the process ignores SIGINT and is killed by the parent on the way out, and exits by
itself when its stdin closes without data, e.g. when the parent was killed).
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import threading


class PlotProcess:
    """The drawing process of one run, started by the constructor (or not: see
    :attr:`started`). ``draw(jobs)`` hands it ``[(kind, data, path), ...]`` (kind
    ``"coefficients"`` or ``"circulation"``) and returns at once; ``wait()`` says whether
    every figure was written; ``close()`` stops it in any state."""

    def __init__(self, timeout=600.0):
        self.timeout = timeout
        self._proc = self._thread = self._reply = None
        if os.environ.get("FDUVLM_PLOT_PROCESS", "1").strip() == "0":
            return
        try:
            self._proc = subprocess.Popen(
                [sys.executable, "-m", "fduvlm.io.plot_process"], stdin=subprocess.PIPE,
                stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        except OSError:
            self._proc = None

    @property
    def started(self):
        return self._proc is not None

    def draw(self, jobs):
        """Send the figures to draw; False where there is no process to draw them."""
        if self._proc is None or self._thread is not None:
            return False
        payload = pickle.dumps([(k, d, str(p)) for k, d, p in jobs],
                               protocol=pickle.HIGHEST_PROTOCOL)

        def talk():  # a thread: the pipe may be smaller than the payload
            try:
                self._reply = self._proc.communicate(payload, timeout=self.timeout)
            except Exception as e:  # noqa: BLE001 (a timeout, a broken pipe: fall back)
                self._reply = e

        self._thread = threading.Thread(target=talk, daemon=True)
        self._thread.start()
        return True

    def wait(self):
        """Block until the process is done; True if it wrote every figure."""
        if self._thread is None:
            return False
        self._thread.join()
        ok = (isinstance(self._reply, tuple) and self._proc.returncode == 0
              and self._reply[0].strip() == b"ok")
        if not ok:
            self.close()
        return ok

    def close(self):
        """Stop the process if it still runs (a failure, a Ctrl-C, a run without plots)."""
        if self._proc is not None and self._proc.poll() is None:
            self._proc.kill()
            self._proc.wait()


def _main():
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent stops the run and this process
    from . import plots

    plots._plt()  # import matplotlib now, while the parent imports JAX and solves
    try:
        jobs = pickle.load(sys.stdin.buffer)
    except EOFError:  # the parent closed the pipe without figures (no plots, or gone)
        return 1
    plots.draw_figures(jobs)
    sys.stdout.write("ok\n")
    return 0


if __name__ == "__main__":
    sys.exit(_main())
