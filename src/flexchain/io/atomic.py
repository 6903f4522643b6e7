"""Safe file writes: a file is either wholly written or left as it was (internal).

What a write does depends on what is at the path already:

- nothing, or a regular file with one link: the data go to a temporary file in the same folder,
  are flushed to disk, and the temporary is renamed over the path (atomic). A new file gets the
  mode ``0o666`` minus the umask, as ``open()`` would give it; an existing file keeps its mode.
- a symbolic link: it is followed (to the end of the chain) and its target is written as above;
  the link itself stays a link.
- a regular file with several hard links: it is written in place (truncated, then written), so
  every name keeps pointing at the same inode and sees the new content. That write is not atomic
  (an interrupted write leaves a short file); the data are complete in memory before the file is
  opened, so only a crash or a full disk during the copy can cut it short.
- a character or block device, a named pipe (FIFO) or a socket: the data are streamed into it
  with an ordinary ``open``/``write``; it is never replaced (``-o /dev/null`` discards the data).
  Writing into a FIFO waits until something reads from it.
- a directory: refused, naming the path.

:func:`check_writable` makes the same decisions without writing, so a command can refuse a bad
output path before it spends minutes computing what it would write there.
"""

from __future__ import annotations

import os
import stat
import tempfile
from pathlib import Path

from flexchain.errors import OutputFolderNotFoundError, OutputPathError

__all__ = ["write_bytes_atomic", "write_text_atomic", "check_writable"]


def _umask() -> int:
    """The process umask, read without changing it where the platform allows."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)  # pragma: no cover - non-Linux fallback (briefly sets the umask)
    os.umask(mask)  # pragma: no cover
    return mask  # pragma: no cover


def _resolve(path: str | os.PathLike[str], field: str) -> tuple[Path, os.stat_result | None]:
    """The path a write goes to (symlinks followed) and its ``stat`` (None if it does not exist)."""
    if str(os.fspath(path)) == "":
        raise OutputPathError(f"{field} = '' is invalid: expected a file path")
    given = Path(path)
    real = Path(os.path.realpath(given))
    try:
        st: os.stat_result | None = os.stat(real)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise OutputPathError(f"{field} = {str(given)!r} cannot be examined: {exc.strerror}") \
            from None
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise OutputPathError(f"{field} = {str(given)!r} is a directory; expected a file path")
    if st is None:
        folder = real.parent
        if not folder.is_dir():
            raise OutputFolderNotFoundError(f"{field} = {str(given)!r}: the folder "
                                            f"{str(folder)!r} does not exist")
    return real, st


def check_writable(path: str | os.PathLike[str], field: str = "output") -> Path:
    """Raise :class:`~flexchain.errors.OutputPathError` unless ``path`` can be written.

    Call it before long work: it refuses an empty path, a directory, a missing folder and a
    folder (or a device or pipe) without write permission, and writes nothing.

    Parameters
    ----------
    path : str or os.PathLike
        The file that will be written.
    field : str
        Name of the option or argument, for the message.

    Returns
    -------
    pathlib.Path
        The path the data will go to (symlinks followed).
    """
    real, st = _resolve(path, field)
    if st is not None and not stat.S_ISREG(st.st_mode):
        if not os.access(real, os.W_OK):
            raise OutputPathError(f"{field} = {str(path)!r} is not writable")
    elif st is not None and st.st_nlink > 1:
        if not os.access(real, os.W_OK):
            raise OutputPathError(f"{field} = {str(path)!r} is not writable")
    elif not os.access(real.parent, os.W_OK | os.X_OK):
        raise OutputPathError(f"{field} = {str(path)!r}: the folder {str(real.parent)!r} is not "
                              "writable")
    return real


def write_bytes_atomic(path: str | os.PathLike[str], data: bytes,
                       field: str = "output") -> Path:
    """Write ``data`` to ``path`` safely (see the module docstring for what happens when).

    A crash or an exception part-way through a regular-file write leaves any previous file
    untouched and no temporary behind.

    Returns
    -------
    pathlib.Path
        ``path`` as given (not the resolved symlink target).
    """
    target = Path(path)
    real, st = _resolve(path, field)
    if st is not None and (not stat.S_ISREG(st.st_mode) or st.st_nlink > 1):
        # a device, FIFO or socket: stream into it; a hard-linked file: write through the link
        with open(real, "wb") as fh:
            fh.write(data)
        return target
    mode = (stat.S_IMODE(st.st_mode) if st is not None else 0o666 & ~_umask())
    fd, tmp = tempfile.mkstemp(prefix=f".{real.name}.", suffix=".tmp", dir=real.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, mode)
        if st is not None and os.geteuid() == 0:
            try:
                os.chown(tmp, st.st_uid, st.st_gid)   # root writing a user's file keeps its owner
            except OSError:  # pragma: no cover
                pass
        os.replace(tmp, real)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    _fsync_folder(real.parent)
    return target


def _fsync_folder(folder: Path) -> None:
    """Flush the rename to disk (best effort: not every file system allows it)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:  # pragma: no cover
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover
        pass
    finally:
        os.close(fd)


def write_text_atomic(path: str | os.PathLike[str], text: str, field: str = "output") -> Path:
    """UTF-8 text version of :func:`write_bytes_atomic`."""
    return write_bytes_atomic(path, text.encode("utf-8"), field)
