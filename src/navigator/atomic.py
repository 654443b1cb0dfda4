"""Output files written whole or not at all: a temporary file beside the target, renamed.

A reader sees the old file or the whole new one, never half of it; on any failure the
temporary file is removed and the target is left as it was. The file ends as an ordinary,
shareable one (0644), not with the temporary file's private 0600.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

OUTPUT_MODE = 0o644


@contextlib.contextmanager
def replaced_atomically(path: Path) -> Iterator[Path]:
    """A temporary path beside ``path`` to write; it replaces ``path`` when the block ends.

    The temporary name keeps ``path``'s suffix, for writers that choose the format by it
    (matplotlib). Raises what creating, writing or renaming raised (``OSError``).
    """
    handle, name = tempfile.mkstemp(
        dir=path.parent, prefix=f".{path.name}.", suffix=f".tmp{path.suffix}"
    )
    os.close(handle)
    temporary = Path(name)
    try:
        yield temporary
        temporary.chmod(OUTPUT_MODE)
        temporary.replace(path)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise


def write_atomically(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` whole (flushed to the disk) or not at all."""
    with replaced_atomically(path) as temporary, temporary.open("wb") as stream:
        stream.write(data)
        stream.flush()
        os.fsync(stream.fileno())
