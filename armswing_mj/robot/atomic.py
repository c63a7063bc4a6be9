"""Atomic file writes: a temporary file in the target's folder, renamed over the target at the end.

A temporary is named ``.NAME.RANDOM.partial.SUFFIX``: hidden, with the target's suffix (so writers
that infer the format from it, matplotlib and ffmpeg, still can), and of a shape no reader of this
project matches (row files are ``NNN.json``, gait files are read by the name given). A run killed
between creating and renaming one leaves it behind; :func:`remove_partials` sweeps them.
"""

from __future__ import annotations

import contextlib
import os
import pathlib
import tempfile
from collections.abc import Iterator

#: The mark of a temporary's name, before the target's suffix.
PARTIAL = ".partial"


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[str]:
    """Yield a temporary path next to ``path`` (same suffix) to write; on success it replaces
    ``path`` with the usual permissions, on any error it is removed and ``path`` is untouched."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=f"{PARTIAL}{path.suffix}", dir=path.parent)
    os.close(fd)
    try:
        yield tmp
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def remove_partials(folder: str | os.PathLike[str]) -> int:
    """Remove the temporaries a killed writer left anywhere under ``folder``; returns how many."""
    stale = [p for p in pathlib.Path(folder).rglob(f".*{PARTIAL}.*") if p.is_file()]
    for p in stale:
        p.unlink()
    return len(stale)
