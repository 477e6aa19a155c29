"""Results appear complete or not at all: files and folders are built aside, then renamed."""
import json
import math
import os
import shutil
import tempfile
from contextlib import contextmanager


def write(path, writer):
    """writer(temporary path) writes the file; it then replaces `path`."""
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    tmp = f"{path}.part{os.getpid()}"
    try:
        writer(tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def write_bytes(path, data):
    """`data` into `path`, flushed to the disk before the rename (a full disk says so then, not
    after the file is in place)."""
    def writer(tmp):
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
    write(path, writer)


def _finite(value):
    """JSON has no NaN or infinity: those (a metric of no data, an error of no estimate) are
    written as null."""
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    if isinstance(value, bool) or value is None or isinstance(value, (int, str)):
        return value
    try:
        v = float(value)
    except (TypeError, ValueError):
        return value
    return v if math.isfinite(v) else None


def write_json(path, data):
    """data as strict JSON (NaN and infinities as null), written atomically."""
    def writer(tmp):
        with open(tmp, "w") as f:
            json.dump(_finite(data), f, indent=1, default=float, allow_nan=False)
    write(path, writer)


MARKER = ".canopy_mcl"   # in every folder folder() writes: only such a folder is ever replaced


class NotOurs(OSError):
    """A path the package would replace holds something it did not write."""


def ours(path):
    """Whether folder() may replace `path`: absent, an empty folder, or one it wrote (its marker)."""
    if not os.path.lexists(path):
        return True
    return os.path.isdir(path) and not os.path.islink(path) and (
        not os.listdir(path) or os.path.isfile(os.path.join(path, MARKER)))


def require_ours(path):
    """NotOurs, naming `path`, unless ours(path)."""
    if not ours(path):
        what = "a symlink" if os.path.islink(path) else "a folder" if os.path.isdir(path) else "a file"
        raise NotOurs(f"{path} is {what} canopy_mcl did not write (no {MARKER} in it): nothing replaced; "
                      "give another output path, or move it away")


@contextmanager
def folder(path):
    """Yields a sibling temporary folder to fill; on success it replaces `path`, on failure it is
    removed. `path` must be absent or a folder this function wrote (its MARKER): anything else
    raises NotOurs before anything is written."""
    path = os.path.abspath(path)
    require_ours(path)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    work = tempfile.mkdtemp(prefix=f".{os.path.basename(path)}.", dir=os.path.dirname(path))
    try:
        yield work
        with open(os.path.join(work, MARKER), "w") as f:
            f.write("written by canopy_mcl: the tools may replace this folder\n")
        require_ours(path)   # checked again: it may have appeared meanwhile
        if os.path.exists(path):
            shutil.rmtree(path)
        os.replace(work, path)
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise
