"""Reading an input file safely (internal): the text of a run or study file (and of the output
manifest), refused without blocking when it is not a small regular UTF-8 file. Used by the one
TOML reader (:mod:`cablers.files.toml`) and by :mod:`cablers.output`; public there as
``cablers.output.read_input_file``."""

from __future__ import annotations

import os
import stat
from pathlib import Path

from cablers.limits import MAX_RUN_FILE_BYTES

__all__ = ["os_reason", "read_input_file"]


def os_reason(exc: OSError) -> str:
    """The one-line reason of an ``OSError`` (its ``strerror``, else its text)."""
    return exc.strerror or str(exc)


def read_input_file(path: str | Path, what: str = "run file") -> str:
    """The text of a run or study file, which must be a regular file of at most
    :data:`~cablers.limits.MAX_RUN_FILE_BYTES` bytes in UTF-8.

    A FIFO, a device (``/dev/zero``), a folder or a larger file is refused without reading it
    (the file is opened non-blocking, so a FIFO without a writer does not hang). Raises
    ``OSError``/``ValueError`` subclasses with a one-line reason (the caller adds the file name).
    """
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(path, flags)
    except OSError as exc:
        raise _InputError(f"cannot read the {what}: {os_reason(exc)}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            kind = (
                "a folder"
                if stat.S_ISDIR(st.st_mode)
                else "a FIFO"
                if stat.S_ISFIFO(st.st_mode)
                else "a device"
                if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode)
                else "not a regular file"
            )
            raise _InputError(f"cannot read the {what}: it is {kind}, not a regular file")
        if st.st_size > MAX_RUN_FILE_BYTES:
            raise _InputError(
                f"cannot read the {what}: {st.st_size} bytes, more than the "
                f"{MAX_RUN_FILE_BYTES} allowed (cablers.limits.MAX_RUN_FILE_BYTES)"
            )
        chunks: list[bytes] = []
        size = 0
        while size <= MAX_RUN_FILE_BYTES:
            try:
                chunk = os.read(fd, 1 << 16)
            except BlockingIOError:  # pragma: no cover - regular files do not block
                break
            except OSError as exc:
                raise _InputError(f"cannot read the {what}: {os_reason(exc)}") from None
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
        if size > MAX_RUN_FILE_BYTES:  # it grew while read
            raise _InputError(
                f"cannot read the {what}: more than {MAX_RUN_FILE_BYTES} bytes "
                "(cablers.limits.MAX_RUN_FILE_BYTES)"
            )
    finally:
        os.close(fd)
    try:
        return b"".join(chunks).decode("utf-8")
    except UnicodeDecodeError as exc:
        raise _InputError(f"cannot read the {what}: not UTF-8 text ({exc.reason})") from None


class _InputError(ValueError):
    """A run or study file that cannot be read (the loaders turn it into a ConfigError)."""
