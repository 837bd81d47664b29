"""Reading the files a user names (private): the one rule for config files and rate tables.

A user file is read only if it is a regular file (never a device such as
``/dev/zero``, a FIFO or a directory) and at most ``limit`` bytes long; the read
itself stops after ``limit + 1`` bytes, whatever the file's size claims to be.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from .errors import ParameterError

_KINDS = ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
          (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
          (stat.S_ISSOCK, "a socket"))


def _kind(mode: int) -> str:
    return next((name for test, name in _KINDS if test(mode)), "not a regular file")


def _size(n: int) -> str:
    return f"{n / 2**20:.3g} MiB" if n >= 2**20 else f"{n:,} bytes"


def read_user_text(field: str, path: str | os.PathLike, limit: int,
                   error: type[ParameterError] = ParameterError) -> str:
    """The UTF-8 text (a byte-order mark dropped) of the regular file ``path`` of at most
    ``limit`` bytes, or raise ``error`` naming ``field``.

    Opened without blocking (a FIFO without a writer would block the open), checked
    with ``fstat`` on the open descriptor, and read at most ``limit + 1`` bytes.
    """
    shown = Path(path)
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0)
                     | getattr(os, "O_NOCTTY", 0) | getattr(os, "O_CLOEXEC", 0)
                     | getattr(os, "O_BINARY", 0))
    except OSError as exc:
        raise error(field, f"cannot read {shown}: {exc.strerror or exc}") from None
    except ValueError as exc:  # an embedded NUL character in the name
        raise error(field, f"cannot read {str(shown)!r}: {exc}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise error(field, f"{shown} is {_kind(st.st_mode)}, not a regular file")
        if st.st_size > limit:
            raise error(field, f"{shown} is {st.st_size:,} bytes; at most {_size(limit)}")
        chunks, total = [], 0
        while total <= limit:
            try:
                chunk = os.read(fd, min(1 << 20, limit + 1 - total))
            except OSError as exc:
                raise error(field, f"cannot read {shown}: {exc.strerror or exc}") from None
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
        if total > limit:  # it grew, or its size was not its length
            raise error(field, f"{shown} is more than {_size(limit)}; at most {_size(limit)}")
    finally:
        os.close(fd)
    try:
        return b"".join(chunks).decode("utf-8-sig")
    except UnicodeDecodeError:
        raise error(field, f"{shown} is not UTF-8 text") from None
