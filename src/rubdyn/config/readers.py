"""Reading a user's input files: text, TOML and two-column CSV tables, one clear line per problem.

Nothing here knows the config's models: `rubdyn.config.schema` validates
what these return. Opening the file itself (folders, devices, sizes) is
`rubdyn.config.files`.
"""

from __future__ import annotations

import re
import tomllib
from pathlib import Path
from typing import Any

from rubdyn.config.files import read_input_bytes
from rubdyn.errors import ConfigError


def parse_toml(text: str, source: str) -> dict[str, Any]:
    """The parsed TOML ``text`` (a leading byte-order mark is allowed), or a ConfigError naming ``source``."""
    try:
        return tomllib.loads(text.removeprefix("\ufeff"))
    except tomllib.TOMLDecodeError as exc:
        twice = re.fullmatch(r"Cannot declare \((.*)\) twice (\(at line \d+, column \d+\))", str(exc))
        if twice:
            # a named table ([node.fan], [contact.fan_tip]) given twice: say which, in TOML's own spelling
            table = ".".join(p.strip().strip("'\"") for p in twice[1].split(",") if p.strip())
            raise ConfigError(
                f"{source}: invalid TOML: table [{table}] is given twice {twice[2]}; each name may appear once"
            ) from None
        raise ConfigError(f"{source}: invalid TOML: {exc}") from None
    except RecursionError:
        raise ConfigError(f"{source}: invalid TOML: arrays or tables nested too deeply") from None


def read_pairs_csv(path: str | Path, what: str, columns: tuple[str, str]) -> tuple[tuple[float, float], ...]:
    """Rows of two numbers from a CSV file (``what``: "ramp table"; ``columns``: their names), ``,`` or ``;`` separated.

    A header row (the first line that is not a comment) and ``#`` comments are
    allowed. A message names the file, the line and what is wrong with it,
    never what the line holds (the file may not be the table the user meant).
    """
    p = Path(path)
    pair = f"'{columns[0]}, {columns[1]}'"
    text = read_text(p, what, f"a CSV of {pair} rows").removeprefix("\ufeff")
    if not text.strip():
        raise ConfigError(f"{p}: the {what} file is empty (a CSV of {pair} rows is expected)")
    rows = []
    header_allowed = True
    for number, line in enumerate(text.splitlines(), start=1):
        body = line.split("#", 1)[0].strip()
        if not body:
            continue
        cells = [c.strip() for c in body.replace(";", ",").split(",") if c.strip()]
        try:
            values = [float(c) for c in cells]
        except ValueError:
            if header_allowed:
                header_allowed = False
                continue  # the header: the first line that is not a comment
            column = next(k for k, c in enumerate(cells, start=1) if not _is_number(c))
            raise ConfigError(
                f"{p}:{number}: expected two numbers {pair}; column {column} of {len(cells)} is not a number"
            ) from None
        header_allowed = False
        if len(values) != 2:
            raise ConfigError(f"{p}:{number}: expected two numbers {pair}, got {len(values)}")
        rows.append((values[0], values[1]))
    return tuple(rows)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def read_text(path: str | Path, what: str, expected: str = "") -> str:
    """The UTF-8 text of a user's input file, or a ConfigError naming the file and the problem.

    ``what`` names the file ("config", "ramp table"); ``expected`` says what a
    file that is not text should have held. A leading byte-order mark stays
    in the text (`parse_toml` accepts it). Folders, devices and FIFOs are
    refused before any read (`rubdyn.config.files.read_input_bytes`).
    """
    p = Path(path)
    data = read_input_bytes(path, what)
    try:
        return data.decode("utf-8").replace("\r\n", "\n").replace("\r", "\n")  # universal newlines, as open() reads
    except UnicodeDecodeError:
        raise ConfigError(f"{p}: not a UTF-8 text file{f' ({expected} is expected)' if expected else ''}") from None


def read_toml(path: str | Path, what: str = "config") -> dict[str, Any]:
    """The parsed TOML file at ``path``, or a ConfigError naming the file and the problem."""
    return parse_toml(read_text(path, what), str(Path(path)))


def files_beside(data: dict[str, Any], folder: Path) -> None:
    """Relative file names in a config (``event.torque``) are relative to the config file's folder."""
    event = data.get("event")
    if not isinstance(event, dict):
        return
    torque = event.get("torque")
    if isinstance(torque, str) and torque.strip() and not Path(torque).is_absolute():  # "" stays: no file named
        data["event"] = {**event, "torque": str(folder / torque)}
