"""The paper's validation: its statements judged on rubdyn's runs of the Table 1 case (``rubdyn reproduce``).

From the built-in Table 1 defaults, for ``paper``, ``coupled`` and
``rotor-stator`` and for ``stator.damping_convention = "paper"`` and
``"modal"`` (docs/theory.md §3): an up and a down sweep over 0.2..2.0 with
full spectra, and warm-started orbits at 0.4, 0.5, ..., 2.0; and, for the
abstract's claim about rotor non-isotropy, up and down sweeps of
``rotor-stator`` and ``coupled`` with an anisotropic rotor support. The points
of each sweep that do not settle are rerun as a small ensemble of perturbed
starts (`rubdyn.analysis.ensemble`); a comparison is decided only when its
difference exceeds the combined spread (docs/theory.md §7.3).

The modules: `cases` (what is run), `runs` (running it and writing the
figures, data and report: `reproduce`), `measures` (measurements on the data),
`thresholds` (the verdicts, the paper's values and what a verdict turns on),
`statements` (one verdict per statement and damping convention), `report`
(the text of ``report.md``) and `figures` (Fig. 3, and saving figures).
"""

from rubdyn.validation.runs import reproduce, run_all, write_outputs

__all__ = ["reproduce", "run_all", "write_outputs"]
