"""One live progress line on stderr for the long stages of a run: compilation, march
periods, optimiser iterations. Output only, no physics.

On a terminal the line is rewritten in place (at most 10 times a second) and ends with the
stage's last state; elsewhere (a log file, CI, a notebook's captured stderr) nothing is
drawn while the stage runs and one line is written when it ends, and every ``log_every``
seconds in between for a long stage, so logs stay short. ``FDUVLM_PROGRESS=0`` (or
:func:`set_enabled` ``(False)``, which ``fduvlm run --quiet`` calls) silences it;
``FDUVLM_PROGRESS=1`` draws the live line even without a terminal.
"""

from __future__ import annotations

import os
import sys
import threading
import time
from contextlib import contextmanager

_ENABLED = None  # None: from FDUVLM_PROGRESS and the terminal


def set_enabled(on: bool | None):
    """Force progress lines on or off for this process (None: back to the default)."""
    global _ENABLED
    _ENABLED = on


def _mode(stream):
    """"live", "log" or "off" for ``stream``."""
    env = os.environ.get("FDUVLM_PROGRESS", "").strip()
    if _ENABLED is False or env == "0":
        return "off"
    if _ENABLED is True or env == "1":
        return "live"
    isatty = getattr(stream, "isatty", None)
    return "live" if callable(isatty) and isatty() else "log"


class Progress:
    """A progress line for a stage ``label`` of ``total`` steps (None: unknown).

    ``update(step, text)`` reports the step reached and a short status; ``close(text)``
    ends the line. ``quiet_below`` (s): a stage that ends sooner writes nothing in log mode
    (short solves stay silent). ``show`` (a caller's ``progress`` argument): None the
    default above, False nothing, True also the end line of a short stage in log mode."""

    def __init__(self, label, total=None, stream=None, quiet_below=2.0, log_every=10.0,
                 show=None):
        self.label, self.total = label, total
        self.stream = sys.stderr if stream is None else stream
        self.mode = "off" if show is False else _mode(self.stream)
        if show is True and self.mode == "log":  # asked for: the end line however short
            quiet_below = 0.0
        self.t0 = time.perf_counter()
        self.quiet_below, self.log_every = quiet_below, log_every
        self._last_draw = -1.0
        self._last_log = self.t0
        self._width = 0
        self._line = ""
        self.step, self.text = 0, ""
        self.closed = False

    def _format(self):
        el = time.perf_counter() - self.t0
        if self.total:
            frac = min(max(self.step / self.total, 0.0), 1.0)
            bar = "#" * int(20 * frac)
            head = f"{self.label} [{bar:<20}] {self.step}/{self.total}"
        else:
            head = f"{self.label}" + (f" {self.step}" if self.step else "")
        return f"  {head}{'  ' + self.text if self.text else ''}  ({el:.1f} s)"

    def _draw(self, force=False):
        now = time.perf_counter()
        if self.mode == "live" and (force or now - self._last_draw >= 0.1):
            line = self._format()
            pad = max(self._width - len(line), 0)
            self.stream.write("\r" + line + " " * pad)
            self.stream.flush()
            self._width = len(line)
            self._last_draw = now
        elif self.mode == "log" and now - self._last_log >= self.log_every:
            self.stream.write(self._format() + "\n")
            self.stream.flush()
            self._last_log = now

    def update(self, step=None, text=None):
        """Report progress: the step reached (None: one more) and a short status text."""
        self.step = self.step + 1 if step is None else step
        if text is not None:
            self.text = text
        if self.mode != "off":
            self._draw()

    def close(self, text=None):
        """End the stage: the live line gets its final state and a newline; in log mode one
        line if the stage lasted ``quiet_below`` seconds or more."""
        if self.closed:
            return
        self.closed = True
        if text is not None:
            self.text = text
        if self.mode == "live":
            self._draw(force=True)
            self.stream.write("\n")
            self.stream.flush()
        elif self.mode == "log" and time.perf_counter() - self.t0 >= self.quiet_below:
            self.stream.write(self._format() + "\n")
            self.stream.flush()


@contextmanager
def ticking(label, stream=None, quiet_below=1.0):
    """A progress line that counts the seconds of a blocking call (compilation): drawn by a
    background thread on a terminal, one line at the end elsewhere if it took
    ``quiet_below`` s or more (nothing for a cached, instant compile)."""
    p = Progress(label, stream=stream, quiet_below=quiet_below)
    stop = threading.Event()

    def tick():
        while not stop.wait(0.25):
            if time.perf_counter() - p.t0 >= quiet_below:
                p._draw(force=True)

    th = None
    if p.mode == "live":
        th = threading.Thread(target=tick, daemon=True)
        th.start()
    try:
        yield p
    finally:
        stop.set()
        if th is not None:
            th.join()
        if p.mode == "live" and p._width == 0:  # never drawn: it was quick
            p.closed = True
        else:
            p.close()
