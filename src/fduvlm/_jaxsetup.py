"""JAX set-up shared by every module that computes: float64 on, and JAX's persistent
compilation cache in the user's cache directory, so that a case structure compiled once is
loaded from disk by every later process (issue 12: a user's first answer).

The cache directory is, in order:

1. ``FDUVLM_CACHE_DIR`` if set: a path, or ``off`` (also ``0``, ``none``, ``false``, empty)
   to disable the cache (the CLI's ``--cache-dir DIR`` and ``--no-cache`` set it);
2. a directory the user gave JAX itself (``JAX_COMPILATION_CACHE_DIR`` or
   ``jax.config.update("jax_compilation_cache_dir", ...)``), left as it is;
3. ``$XDG_CACHE_HOME/fduvlm/jax`` (``~/.cache/fduvlm/jax``).

A directory that cannot be created disables the cache with one warning; nothing fails. JAX
keys every entry on the program text, the JAX/XLA versions and the device, so a stale entry
is never used. Like any executable cache it is trusted: do not point it at a directory that
others can write.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import jax

OFF = ("", "0", "off", "none", "false", "no")
MIN_COMPILE_TIME_S = 0.05  # programs that compile faster than this are not written to disk
# (eager single operations compile in 10-30 ms and stay out; the t = 0 nodes and geometry
# checks, 0.1-0.2 s each, are loaded from disk instead: issue 12, session 16)

_state = {"dir": None, "configured": False}


def default_cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "fduvlm" / "jax"


def cache_dir():
    """The persistent compilation cache directory in use (a ``str``), or None when off."""
    configure()
    return jax.config.jax_compilation_cache_dir


def configure(force: bool = False):
    """Turn on float64 and the persistent compilation cache (see the module docstring).

    Runs once per process; ``force=True`` re-reads ``FDUVLM_CACHE_DIR`` (the CLI's flags)
    and re-initialises JAX's cache if it was already in use. Returns the cache directory or
    None."""
    jax.config.update("jax_enable_x64", True)
    if _state["configured"] and not force:
        return _state["dir"]
    _state["configured"] = True
    env = os.environ.get("FDUVLM_CACHE_DIR")
    current = jax.config.jax_compilation_cache_dir
    if env is None and current and current != _state["dir"]:
        path = current  # the user's own JAX setting
    elif env is not None and env.strip().lower() in OFF:
        path = None
    else:
        path = str(Path(env).expanduser() if env else default_cache_dir())
        try:
            Path(path).mkdir(parents=True, exist_ok=True)
            if not os.access(path, os.W_OK):
                raise PermissionError(path)
        except OSError as e:
            warnings.warn(f"fduvlm: the compilation cache directory {path} cannot be used "
                          f"({e.__class__.__name__}); compiled programs are not kept between "
                          "runs (set FDUVLM_CACHE_DIR to a writable directory, or to 'off')",
                          stacklevel=2)
            path = None
    if path != current:
        _reset_jax_cache()
        jax.config.update("jax_compilation_cache_dir", path)
    if path is not None and jax.config.jax_persistent_cache_min_compile_time_secs == 1.0:
        jax.config.update("jax_persistent_cache_min_compile_time_secs", MIN_COMPILE_TIME_S)
    _state["dir"] = path
    return path


def _reset_jax_cache():
    try:
        from jax.experimental.compilation_cache import compilation_cache as cc

        cc.reset_cache()
    except Exception:  # pragma: no cover - an older/newer JAX without the helper
        pass
