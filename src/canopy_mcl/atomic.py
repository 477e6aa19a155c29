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


@contextmanager
def folder(path):
    """Yields a sibling temporary folder to fill; on success it replaces `path` (anything there
    before goes), on failure it is removed."""
    path = os.path.abspath(path)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    work = tempfile.mkdtemp(prefix=f".{os.path.basename(path)}.", dir=os.path.dirname(path))
    try:
        yield work
        if os.path.exists(path):
            shutil.rmtree(path)
        os.replace(work, path)
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise
