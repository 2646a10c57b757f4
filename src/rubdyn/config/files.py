"""Opening the files a user names (config, study, torque and ramp tables, ROSS rotor): one line per problem.

A name that is empty, a folder, a device (``/dev/null``, ``/dev/zero``), a
FIFO or a socket is reported as what it is, before anything is read: a FIFO
would block the read until a writer comes, a device may never end. Messages
name the file and say what is wrong; they never quote what the file holds
(a table given by mistake may be a private file).
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from rubdyn.errors import ConfigError

#: the largest input file read, in bytes: configs and tables are kilobytes, a larger file is a wrong one
MAX_INPUT_BYTES = 256 * 2**20

#: what a file that is neither a regular file nor a folder is, by its mode
_SPECIAL = (
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISFIFO, "a named pipe (FIFO)"),
    (stat.S_ISSOCK, "a socket"),
)


def _kind(mode: int) -> str:
    """What a file of ``mode`` is, in words, for a file that is neither a regular file nor a folder."""
    return next((name for test, name in _SPECIAL if test(mode)), "a special file")


def _not_regular(p: Path, mode: int, what: str) -> ConfigError:
    if stat.S_ISDIR(mode):
        return ConfigError(f"{p}: is a directory, not a {what} file")
    return ConfigError(f"{p}: is {_kind(mode)}, not a regular file; give a {what} file")


def check_input_file(path: str | Path, what: str) -> Path:
    """``path`` as a Path if it names a regular file (symbolic links followed), else a ConfigError saying what it is.

    ``what`` names the file in the message ("config", "torque table").
    """
    if not str(path).strip():
        raise ConfigError(f"the {what} file name is empty")
    p = Path(path)
    try:
        mode = p.stat().st_mode
    except FileNotFoundError:
        raise ConfigError(f"{p}: {what} file not found") from None
    except NotADirectoryError:
        raise ConfigError(f"{p}: {what} file not found (a part of the path is not a folder)") from None
    except OSError as exc:  # permissions on a parent, a loop of links, a name too long
        raise ConfigError(f"{p}: cannot open the {what} file ({exc.strerror or type(exc).__name__})") from None
    if not stat.S_ISREG(mode):
        raise _not_regular(p, mode, what)
    return p


def read_input_bytes(path: str | Path, what: str) -> bytes:
    """The bytes of a user's input file (`check_input_file`), read without blocking and at most `MAX_INPUT_BYTES`.

    The file is opened without blocking and checked again once open, so a
    name swapped for a FIFO or a device in between is refused, not waited on.
    """
    p = check_input_file(path, what)
    try:
        fd = os.open(p, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read the {what} file ({exc.strerror or type(exc).__name__})") from None
    with os.fdopen(fd, "rb") as fh:
        info = os.fstat(fh.fileno())
        if not stat.S_ISREG(info.st_mode):
            raise _not_regular(p, info.st_mode, what)
        if info.st_size > MAX_INPUT_BYTES:
            raise ConfigError(
                f"{p}: the {what} file holds {info.st_size} bytes; rubdyn reads input files of at most "
                f"{MAX_INPUT_BYTES // 2**20} MiB"
            )
        try:
            data = fh.read(MAX_INPUT_BYTES + 1)
        except OSError as exc:
            raise ConfigError(f"{p}: cannot read the {what} file ({exc.strerror or type(exc).__name__})") from None
    if len(data) > MAX_INPUT_BYTES:  # a file that grows while it is read, or says it has no size (/proc)
        raise ConfigError(f"{p}: the {what} file holds more than {MAX_INPUT_BYTES // 2**20} MiB; rubdyn reads less")
    return data
