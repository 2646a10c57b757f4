"""`rubdyn simulate`: the time response at one speed, its summary table, the orbit and spectrum figures.

Registered in `rubdyn.cli.app`; like every command module it does not import
`rubdyn.cli.app` (which imports it), and it imports the analysis layer only
inside the command, so ``--help`` stays cheap.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from rubdyn.cli.common import (
    EXIT_ENDED_EARLY,
    ConfigArg,
    FormulationOpt,
    RpmFlag,
    check_outputs,
    err,
    flag_errors,
    out,
    out_option,
    plot_option,
    say_notes,
    speed_value,
)
from rubdyn.cli.common import load as _load
from rubdyn.errors import ConfigError

if TYPE_CHECKING:
    from rich.table import Table


def _summary_table(ds, cfg) -> Table:
    """The one-screen summary of a time response (`rubdyn.analysis.summary`), as a table."""
    from rich.table import Table

    from rubdyn.analysis.summary import time_response_rows, time_response_title
    from rubdyn.config.units import is_physical

    table = Table(title=time_response_title(ds), show_header=True)
    table.add_column("quantity")
    table.add_column("value" if is_physical(ds) else "normalised", justify="right")
    for row in time_response_rows(ds, cfg):
        table.add_row(*row)
    return table


def _normalised_line(cfg) -> str:
    return (
        f"zeta_r={cfg.rotor.zeta:.4g} gamma_m={cfg.stator.mass_ratio:.4g} gamma_k={cfg.stator.stiffness_ratio:.4g} "
        f"zeta_s={cfg.stator.zeta:.4g} ({cfg.stator.damping_convention}) gamma_c={cfg.contact.stiffness_ratio:.4g} "
        f"c_c={cfg.contact.damping:.4g} mu={cfg.contact.friction:.4g} h={cfg.contact.clearance:.4g} "
        f"gamma_w={cfg.wing.mass_ratio:.4g} kappa_w={cfg.wing.stiffness_ratio:.4g} zeta_w={cfg.wing.zeta:.4g}"
    )


@flag_errors
def simulate(
    config: ConfigArg = None,
    speed: Annotated[
        float | None,
        typer.Option(
            "--speed", "-s", help="Shaft speed, > 0: rpm for a physical config, else Omega/omega_r.", show_default=False
        ),
    ] = None,
    rpm: RpmFlag = False,
    formulation: FormulationOpt = None,
    out_path: out_option("the steady time history") = None,
    plot: plot_option("the orbit plot") = None,
    spectrum_plot: Annotated[
        Path | None,
        typer.Option(
            "--spectrum-plot",
            help="Save the full spectrum (rotor blue, stator green, dB; an existing file is replaced).",
            show_default=False,
        ),
    ] = None,
) -> None:
    """Time response at one speed: transient until steady, then a recorded steady window.

    The window is record_periods forcing periods sampled at samples_per_period points each
    (so spectra have no leakage); the summary says whether the stroboscopic (phase-0) map
    converged. A runaway (amplitude past solver.runaway_amplitude) is reported as such, never as an
    amplitude, with its cause when it is recognisable (friction-driven backward whirl: dry whip), and
    exits 1 (as a numerical failure does) after the outputs are written.
    --rpm is a flag: 'simulate CONFIG --rpm --speed 3000' is 3000 rpm.
    """
    from rubdyn.analysis.simulate import simulate as run

    check_outputs(out_path, plot=plot, spectrum_plot=spectrum_plot)
    cfg = _load(config, formulation)
    if speed is None:
        raise ConfigError("give --speed (rpm for a physical config, else Omega/omega_r)", "speed")
    omega = speed_value(cfg, speed, "speed", rpm)
    from rubdyn.cli.clock import Timed, stamp

    with Timed() as timed, err.status("integrating (the first run compiles the solver, ~10 s)"):
        ds = run(cfg, omega)
    if cfg.dimensional is not None:
        out.print(f"normalised parameters: {_normalised_line(cfg)}")
    stamp(ds, timed)
    say_notes()
    out.print(_summary_table(ds, cfg))
    from rubdyn.cli.common import print_reduction

    print_reduction(ds.attrs)
    if ds.attrs["message"] != "ok":
        (out if ds.attrs["status"] == "runaway" else err).print(ds.attrs["message"], highlight=False)
    if out_path is not None:
        from rubdyn.io import write_netcdf

        write_netcdf(ds, out_path)
        out.print(f"wrote {out_path}", highlight=False)
    if plot is not None:
        from rubdyn.plots.orbit import orbit_figure
        from rubdyn.plots.style import save_figure

        save_figure(orbit_figure(ds), plot)
        out.print(f"wrote {plot}", highlight=False)
    if spectrum_plot is not None and ds.sizes["time"]:
        from rubdyn.plots.spectrum import spectrum_figure
        from rubdyn.plots.style import save_figure
        from rubdyn.post.spectrum import spectrum

        save_figure(spectrum_figure(spectrum(ds)), spectrum_plot)
        out.print(f"wrote {spectrum_plot}")
    elif spectrum_plot is not None:
        err.print(f"--spectrum-plot: not written, there is no steady window ({ds.attrs['status']})", highlight=False)
    if ds.attrs["status"] != "ok":
        raise typer.Exit(EXIT_ENDED_EARLY)
