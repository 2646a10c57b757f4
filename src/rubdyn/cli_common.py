"""What the CLI modules share: the consoles (no markup, so user text prints as it is) and choices."""

from __future__ import annotations

from enum import Enum

from rich.console import Console

out = Console(markup=False, highlight=False)
err = Console(stderr=True, markup=False, highlight=False)


class FormulationChoice(str, Enum):
    rotor_stator = "rotor-stator"
    paper = "paper"
    coupled = "coupled"
