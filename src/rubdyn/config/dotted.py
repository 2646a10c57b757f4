"""Setting one value of a config's data by its dotted path (``contact.friction``): studies and `Model.replace`."""

from __future__ import annotations

from typing import Any

from rubdyn.config.system import NAMED_TABLES
from rubdyn.errors import ConfigError, shown


def set_dotted(data: dict[str, Any], dotted: str, value: Any) -> None:
    """Set the config value at the dotted path (``contact.clearance``; ``contact.fan_tip.clearance`` in a general config).

    ``data`` is a config's plain dict (the parsed TOML, `rubdyn.Config.to_dict`),
    changed in place; the caller validates it. A named table of a general
    config (``[contact.NAME]``, ``[node.NAME]``, ...) must exist: a misspelt
    name is an error, not a new table.
    """
    parts = dotted.split(".")
    if data.get("formulation") == "general" and len(parts) > 2 and parts[0] in NAMED_TABLES:
        tables = data.get(parts[0])
        if not isinstance(tables, dict) or parts[1] not in tables:
            names = ", ".join(tables) if isinstance(tables, dict) else "none"
            raise ConfigError(
                f"parameter {shown(dotted)}: the config has no [{parts[0]}.{parts[1]}] ({parts[0]}: {names})"
            )
    node = data
    for part in parts[:-1]:
        node = node.setdefault(part, {})
        if not isinstance(node, dict):
            raise ConfigError(f"parameter {shown(dotted)} is not a config field")
    node[parts[-1]] = value
