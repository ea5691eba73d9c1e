"""results.json writer (atomic: a crash never leaves a half-written file)."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path


def _umask_mode(mode=0o666):
    """``mode`` filtered by the process umask (what ``open`` would give a new file)."""
    um = os.umask(0)
    os.umask(um)
    return mode & ~um


def write_results(results, directory) -> Path:
    """Write ``results.json`` atomically (a temporary file beside it, flushed and renamed)
    with the mode a new file gets under the umask (0644 under the usual 022); the temporary
    file never outlives a failure."""
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    path = d / "results.json"
    text = json.dumps(results.to_dict(), indent=1)
    fd, tmp = tempfile.mkstemp(dir=d, prefix=".results.", suffix=".json")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, _umask_mode())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path
