"""The progress line (fduvlm.io.progress): live on a terminal, one line in logs, silent
when asked, and throttled."""

import io
import time

from fduvlm.io import progress as P


class TTY(io.StringIO):
    def isatty(self):
        return True


def test_log_mode_writes_one_line_for_a_long_stage_and_nothing_for_a_short(monkeypatch):
    monkeypatch.delenv("FDUVLM_PROGRESS", raising=False)
    s = io.StringIO()
    p = P.Progress("stage", total=4, stream=s, quiet_below=10.0)
    for k in range(4):
        p.update(k + 1, "x")
    p.close()
    assert s.getvalue() == ""
    p = P.Progress("stage", total=4, stream=s, quiet_below=0.0)
    for k in range(4):
        p.update(k + 1, "ok")
    p.close("done")
    out = s.getvalue()
    assert out.count("\n") == 1 and "\r" not in out
    assert "stage [####################] 4/4  done" in out


def test_live_mode_rewrites_one_line_throttled_and_ends_it(monkeypatch):
    monkeypatch.delenv("FDUVLM_PROGRESS", raising=False)
    s = TTY()
    p = P.Progress("iterations", stream=s)
    for k in range(1000):
        p.update(k, f"J {k}")
    p.close("converged")
    out = s.getvalue()
    assert out.endswith("\n") and out.count("\n") == 1
    assert 1 <= out.count("\r") < 50  # at most 10 draws a second, not 1000
    assert out.rstrip().endswith("s)") and "converged" in out.split("\r")[-1]


def test_silenced_by_environment_and_by_set_enabled(monkeypatch):
    s = TTY()
    monkeypatch.setenv("FDUVLM_PROGRESS", "0")
    p = P.Progress("x", stream=s, quiet_below=0.0)
    p.update(1)
    p.close()
    monkeypatch.delenv("FDUVLM_PROGRESS")
    P.set_enabled(False)
    try:
        p = P.Progress("x", stream=s, quiet_below=0.0)
        p.update(1)
        p.close()
    finally:
        P.set_enabled(None)
    assert s.getvalue() == ""
    monkeypatch.setenv("FDUVLM_PROGRESS", "1")
    assert P.Progress("x", stream=io.StringIO()).mode == "live"


def test_ticking_counts_a_blocking_call_only_when_it_is_slow(monkeypatch):
    monkeypatch.delenv("FDUVLM_PROGRESS", raising=False)
    s = TTY()
    with P.ticking("compiling", stream=s, quiet_below=0.3):
        pass
    assert s.getvalue() == ""
    with P.ticking("compiling", stream=s, quiet_below=0.3):
        time.sleep(0.9)
    out = s.getvalue()
    assert "compiling" in out and out.endswith("\n") and out.count("\r") >= 2
