"""Atomic file writes: the one home of how the project puts a file in place (both halves).

Every file is written under a temporary name in its own folder and renamed over the target
(``os.replace``, atomic on POSIX within one file system), so a reader, a concurrent writer or an
interruption never sees a half-written file: the target is either the old file or the new one.
The journals (``optimise.journal``) are the one exception: they are appended to, line by line.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from pathlib import Path


@contextlib.contextmanager
def atomic_path(path: str | Path):
    """Yield a temporary path beside ``path`` (same suffix, so writers that infer a format from
    it still do); on success it is renamed onto ``path``, on an exception it is removed."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}")
    os.close(fd)
    tmp = Path(tmp)
    try:
        yield tmp
        os.chmod(tmp, 0o644)   # mkstemp makes it private; a written report is not
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (flushed to disk before the rename)."""
    path = Path(path)
    with atomic_path(path) as tmp, open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    return path


def write_json_atomic(path: str | Path, document, *, indent: int | None = 1,
                      sort_keys: bool = False) -> Path:
    """Write ``document`` as JSON (one trailing newline) to ``path`` atomically; a path ending
    in ``.gz`` is gzip-compressed, with no time stamp in the header (the same document gives
    the same bytes)."""
    text = json.dumps(document, indent=indent, sort_keys=sort_keys) + "\n"
    path = Path(path)
    if path.suffix != ".gz":
        return write_text_atomic(path, text)
    import gzip

    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        f.write(gzip.compress(text.encode("utf-8"), mtime=0))
        f.flush()
        os.fsync(f.fileno())
    return path


def read_json(path: str | Path):
    """The JSON document in ``path`` (gzip-compressed where it ends in ``.gz``)."""
    path = Path(path)
    if path.suffix == ".gz":
        import gzip

        return json.loads(gzip.decompress(path.read_bytes()).decode("utf-8"))
    return json.loads(path.read_text())
