"""The validation's own figure (the paper's Fig. 3) and the saving of every figure as PNG and PDF."""

from __future__ import annotations

from pathlib import Path

from rubdyn.validation.cases import FORMULATIONS


def _save(fig, path: Path) -> list[Path]:
    from rubdyn.plots.style import save_figure

    pdf = save_figure(fig, path.with_suffix(".pdf"), dpi=None, close=False)
    return [save_figure(fig, path.with_suffix(".png")), pdf]


def fig3_figure(runs: dict, convention: str):
    """Fig. 3: max wing amplitude vs speed with the wing DOF, and the rotor with and without it."""
    from rubdyn.plots.style import SPEED_LABEL, pyplot

    plt = pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(10.5, 7), sharex=True, constrained_layout=True)
    colours = {"paper": "tab:orange", "coupled": "tab:purple", "rotor-stator": "tab:blue"}
    for formulation in FORMULATIONS:
        ds = runs[(formulation, convention)][0]
        for j, direction in enumerate(ds.direction.values):
            ls = "-" if direction == "up" else "--"
            label = f"{formulation} ({direction})"
            if formulation != "rotor-stator":
                axes[0].plot(ds.speed, ds.wing_max.values[j], color=colours[formulation], ls=ls, lw=1.2, label=label)
            axes[1].plot(ds.speed, ds.rotor_max.values[j], color=colours[formulation], ls=ls, lw=1.2, label=label)
    axes[0].set_ylabel("max |wing| [h-units]")
    axes[0].set_title(f"Fig. 3: wing and rotor amplitude, with and without the wing DOF ({convention} stator damping)")
    axes[1].set_ylabel("max |rotor|, absolute [h-units]")
    axes[1].set_xlabel(SPEED_LABEL)
    for ax in axes:
        # log scale: the undamped paper wing resonance is two orders above the rest
        ax.set_yscale("log")
        ax.grid(True, which="both", lw=0.3)
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)  # off the data
    return fig
