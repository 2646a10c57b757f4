"""What every rubdyn figure shares: the colours, the styles of sweep directions and regimes, saving.

Colours are fixed across rubdyn: rotor blue, stator green, wing orange,
points at excitation phase 0 in black. Nothing here selects a matplotlib
backend: the CLI chooses one that draws to files, a notebook keeps its own.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

ROTOR = "tab:blue"
STATOR = "tab:green"
WING = "tab:orange"
PHASE0 = "black"

DIRECTION_STYLE = {
    "up": dict(color="tab:blue", ls="-", marker="", label="up sweep"),
    "down": dict(color="tab:red", ls="--", marker="", label="down sweep"),
    "cold": dict(color="0.2", ls="", marker=".", label="cold starts"),
}
REGIME_COLOURS = {
    "no-contact": "#d9d9d9",
    "full-annular-rub": "#1b9e77",
    "periodic-partial-rub": "#7fc97f",
    "quasi-periodic": "#fdc086",
    "chaotic": "#e7298a",
    "self-excited-whirl": "#7570b3",
    "undetermined": "#a6761d",
    "runaway": "#000000",
    "failed": "#7f0000",
    "not-run": "#ffffff",
}

#: the regime whose cells are white, like missing data: the key shows one white swatch for both
EMPTY_REGIME = "not-run"
#: the unit marker of a dimensionless quantity (a ratio, a share, a probability)
DIMENSIONLESS = "[-]"
#: the unit of a study parameter: config values are normalised (lengths in h, the rest ratios; docs/theory.md §1)
PARAMETER_UNIT = "[normalised]"
#: the unit marker of a categorical axis (directions, regimes, names)
CATEGORY = "[category]"
#: the speed axis of every figure
SPEED_LABEL = f"speed Omega/omega_r {DIMENSIONLESS}"


def regime_key_handles(nan_note: str | None = None) -> list:
    """Legend handles for every regime colour, runaway and failed included, whether or not they occur.

    A fixed key lets a reader tell a regime that is absent from one that is
    drawn in a colour they do not know. White appears once: ``not-run`` cells
    and cells with no data look alike, so one swatch names both (``nan_note``
    says what an empty cell means in that figure).
    """
    from matplotlib.patches import Patch

    empty = f"{EMPTY_REGIME} / {nan_note} (white)" if nan_note else f"{EMPTY_REGIME} (white)"
    return [
        Patch(facecolor=colour, edgecolor="0.4", lw=0.5, label=empty if regime == EMPTY_REGIME else regime)
        for regime, colour in REGIME_COLOURS.items()
    ]


def add_regime_key(fig, nan_note: str) -> None:
    """The regime key (`regime_key_handles`) below the figure, outside every axes, so it never covers data."""
    fig.legend(
        handles=regime_key_handles(nan_note=nan_note),
        loc="outside lower center",
        ncol=5,
        fontsize=8,
        frameon=False,
    )


def pyplot():
    """`matplotlib.pyplot` with whatever backend the caller chose: figures are drawn here, never shown."""
    import matplotlib.pyplot as plt

    return plt


FIGURE_DPI = 150


def save_figure(fig, path: str | Path, *, dpi: float | None = FIGURE_DPI, close: bool = True) -> Path:
    """Save a figure atomically (`rubdyn.io.atomic_write`; format from the suffix) and close it.

    An existing file at ``path`` is replaced. ``dpi=None`` keeps matplotlib's
    default; ``close=False`` keeps the figure open (to save it again in another format).
    """
    from rubdyn.io import atomic_write, check_output_path

    plt = pyplot()
    target = check_output_path(path, kind="figure", option="figure")
    with atomic_write(target, option="figure") as tmp:
        fig.savefig(tmp, format=target.suffix.lower().removeprefix("."), dpi=dpi)
    if close:
        plt.close(fig)
    return target


def cell_edges(values: np.ndarray) -> np.ndarray:
    """Edges of the cells centred on ``values`` (for `pcolormesh`); one value gets a cell of width 1."""
    if values.size == 1:
        return np.array([values[0] - 0.5, values[0] + 0.5])
    mid = 0.5 * (values[1:] + values[:-1])
    return np.concatenate([[2 * values[0] - mid[0]], mid, [2 * values[-1] - mid[-1]]])


def length_unit(ds) -> str:
    """The length unit a figure of ``ds`` labels: mm for a config in physical units (its lengths are mm), else h-units."""
    from rubdyn.config.units import scales_in

    return "mm" if scales_in(ds).physical else "h-units"


def speed_label(ds) -> str:
    """The speed axis label of a figure of ``ds``: in its units (rpm) when it is physical, else ``Omega/omega_r``."""
    from rubdyn.config.units import is_physical

    return f"shaft speed [{ds.speed.attrs['units']}]" if is_physical(ds) else SPEED_LABEL


def speed_said(ds, value: float, digits: int = 4) -> str:
    """A speed for a figure's title: ``Omega = 3000 rpm`` for a physical result, else ``Omega/omega_r = 0.75``."""
    from rubdyn.config.units import attribute_units, is_physical

    if is_physical(ds):
        return f"Omega = {value:.{digits}g} {attribute_units(ds, 'speed') or ds.speed.attrs.get('units', '')}"
    return f"Omega/omega_r = {value:.{digits}g}"
