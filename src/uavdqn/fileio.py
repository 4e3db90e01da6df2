"""Files written so that a crash never leaves half of one: write aside, then rename.

Every file and folder the package writes (city files, run configs, CSV summaries, checkpoints,
pictures, videos, the 3D viewer) goes through these helpers, so an existing file survives any
error (a kill, a full disk) while its replacement is being written.
"""

from __future__ import annotations

import io
import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def stand_in(final: str | os.PathLike) -> Iterator[None]:
    """An ``OSError`` raised while ``final`` is written through a temporary file or folder
    names ``final`` (the file the user asked for), not the stand-in (``.name.x1y2.tmp``)."""
    try:
        yield
    except OSError as err:
        if err.filename is None or os.fspath(err.filename) == os.fspath(final):
            raise
        raise OSError(err.errno, err.strerror or str(err), os.fspath(final)) from err


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` via a temporary file in the same folder and a rename,
    so a crash never leaves a half-written file and an existing file survives any error."""
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (temporary file in the same folder, then rename)."""
    path = Path(path)
    with stand_in(path):
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        try:
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
                fh.flush()
                os.fsync(fh.fileno())
            os.chmod(tmp, file_mode())  # mkstemp makes 0600; give the usual permissions
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise


def staging_dir(parent: Path, prefix: str) -> Path:
    """A new empty folder in ``parent`` to build a folder in before :func:`replace_dir` moves
    it into place; it gets the usual permissions (``mkdtemp`` alone makes it 0700, unreadable
    by the group that shares a run folder)."""
    tmp = Path(tempfile.mkdtemp(prefix=prefix, dir=parent))
    os.chmod(tmp, 0o777 & ~_umask())
    return tmp


def replace_dir(src: Path, final: Path) -> None:
    """Move the complete folder ``src`` to ``final`` (same file system), replacing any folder
    there: the old one is moved aside first, so a crash leaves one of the two, never a mix
    (and :func:`recover_dir` puts an old one that a crash left aside back in place)."""
    recover_dir(final)
    if final.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{final.name}.old.", dir=final.parent))
        os.replace(final, old / final.name)
        os.replace(src, final)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(src, final)


def recover_dir(final: Path) -> bool:
    """Put back the folder :func:`replace_dir` had moved aside when a crash (a kill between
    its two renames) left ``final`` missing; returns whether it did. The old folder is the
    one the rest of the run folder still describes (the new one was never in place)."""
    if final.exists():
        return False
    aside = sorted(final.parent.glob(f".{final.name}.old.*/{final.name}"))
    if len(aside) != 1:
        return False
    os.replace(aside[0], final)
    shutil.rmtree(aside[0].parent, ignore_errors=True)
    return True


def save_figure(fig, out: str | os.PathLike) -> Path:
    """Save a matplotlib figure as PNG atomically and close it."""
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", bbox_inches="tight")
    plt.close(fig)
    out = Path(out)
    atomic_write_bytes(out, buf.getvalue())
    return out


def file_mode() -> int:
    """The permissions a new file gets here (0666 less the umask)."""
    return 0o666 & ~_umask()


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
