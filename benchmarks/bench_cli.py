"""Benchmark: how fast the ``rubdyn`` command answers, each call in a fresh process.

Prints, with the machine load (`os.getloadavg`) before each part:

- an import-time profile of a warm ``simulate`` (``python -X importtime``):
  the top-level imports with the largest cumulative time, the modules with
  the largest own time, and whether Dask, distributed or the harmonic-balance
  modules were imported (a warm simulate needs none of them);
- ``rubdyn --help`` and ``rubdyn CMD --help`` for every command;
- ``simulate`` with a warm numba cache (its second call);
- the first call of ``simulate``, ``ramp`` and ``hb`` with an empty numba
  cache: each in a fresh process with its own empty temporary
  ``NUMBA_CACHE_DIR``, so the source tree's cache is left as it is.

Every time is the wall time of the whole process (the median of
``--repeat`` runs) and its CPU time (user + system, of the process and its
children): on a loaded machine the wall time grows with the load, the CPU
time much less. Runs this tree's rubdyn (its ``src`` first on
``PYTHONPATH``). With ``--baseline CHECKOUT`` every timing runs that
checkout's rubdyn too, alternating the two run by run so that both see the
same load, and prints the ratio (this tree / baseline). About 2-4 minutes
(the cold calls compile the solver three times), twice that with a baseline.

    python benchmarks/bench_cli.py
    python benchmarks/bench_cli.py --repeat 5 --skip-cold
    python benchmarks/bench_cli.py --baseline ../rubdyn-0.1   # before/after, in the same run
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"  # the configs come from this checkout, whatever --tree is
COMMANDS = ("simulate", "modes", "sweep", "reproduce", "study", "plot-study", "hb", "ramp")
#: the calls timed; ``{out}`` is a scratch folder
SIMULATE = ["simulate", str(EXAMPLES / "paper.toml"), "--speed", "0.75", "--out", "{out}/run.nc"]
RAMP = [
    "ramp",
    str(EXAMPLES / "paper.toml"),
    "--profile",
    "linear",
    "--start",
    "1.0",
    "--stop",
    "0.9",
    "--rate",
    "0.01",
    "--out",
    "{out}/ramp.nc",
]
HB = [
    "hb",
    str(EXAMPLES / "paper.toml"),
    "--start",
    "0.5",
    "--stop",
    "1.0",
    "--harmonics",
    "10",
    "--out",
    "{out}/hb.nc",
]
#: what a warm simulate must not import
NOT_FOR_SIMULATE = ("dask", "distributed", "rubdyn.hb")
TOP = 15  # rows of each import table
IMPORT_LINE = re.compile(r"^import time:\s+(\d+) \|\s+(\d+) \| (\s*)(\S+)\s*$")


def load() -> str:
    one, five, fifteen = os.getloadavg()
    return f"load {one:.2f} {five:.2f} {fifteen:.2f} ({os.cpu_count()} cores)"


def environment(tree: Path, **extra: str) -> dict[str, str]:
    """The environment of a timed process: the rubdyn of ``tree`` first on the path, and ``extra``."""
    path = os.pathsep.join([str(tree / "src"), *filter(None, [os.environ.get("PYTHONPATH")])])
    return {**os.environ, "PYTHONPATH": path, **extra}


def run(tree: Path, args: list[str], out: Path, python: tuple[str, ...] = (), **env: str):
    """Run ``python [python...] -m rubdyn ARGS`` of ``tree`` once: (wall s, CPU s, the process)."""
    argv = [sys.executable, *python, "-m", "rubdyn", *(a.format(out=out) for a in args)]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(argv, env=environment(tree, **env), capture_output=True, text=True, check=False)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if done.returncode not in (0, 1):
        raise SystemExit(f"rubdyn {' '.join(args)} failed ({done.returncode}):\n{done.stderr[-2000:]}")
    return wall, cpu, done


def report(label: str, times: dict[str, list[tuple[float, float]]]) -> None:
    """One line per tree (median wall and CPU of its runs, the load now), then the ratio to the baseline."""
    medians = {}
    for name, runs in times.items():
        wall = statistics.median(w for w, _ in runs)
        cpu = statistics.median(c for _, c in runs)
        medians[name] = wall, cpu
        least = f" (min {min(w for w, _ in runs):.3f})" if len(runs) > 1 else ""
        print(f"  {label:<24} {name:<8} wall {wall:7.3f} s{least}   CPU {cpu:7.3f} s   [{load()}]")
        label = ""
    if "baseline" in medians:
        (wall, cpu), (wall0, cpu0) = medians["this"], medians["baseline"]
        print(f"  {'':<24} {'ratio':<8} wall {wall / wall0:7.2f}     CPU {cpu / cpu0:7.2f}   (this / baseline)")


def timed(label: str, args: list[str], trees: dict[str, Path], out: Path, repeat: int, cold: bool = False) -> None:
    """Time ``rubdyn ARGS`` ``repeat`` times per tree, alternating the trees (``cold``: each with an empty
    temporary ``NUMBA_CACHE_DIR``, so the tree's own cache is left as it is)."""
    times: dict[str, list[tuple[float, float]]] = {name: [] for name in trees}
    for _ in range(repeat):
        for name, tree in trees.items():
            if cold:
                with tempfile.TemporaryDirectory(prefix="rubdyn-numba-") as cache:
                    wall, cpu, _ = run(tree, args, out, NUMBA_CACHE_DIR=cache)
            else:
                wall, cpu, _ = run(tree, args, out)
            times[name].append((wall, cpu))
    report(label, times)


def import_profile(tree: Path, out: Path) -> None:
    """The ``-X importtime`` profile of a warm simulate: top-level and own times, and what must not be there."""
    print(f"import-time profile of a warm 'rubdyn simulate' of {tree} [{load()}]")
    _, _, done = run(tree, SIMULATE, out, python=("-X", "importtime"))
    rows = []
    for line in done.stderr.splitlines():
        match = IMPORT_LINE.match(line)
        if match:
            own, cumulative, indent, name = match.groups()
            rows.append((int(own), int(cumulative), len(indent), name))
    total = sum(own for own, *_ in rows)
    print(f"  {len(rows)} modules, {total / 1e6:.3f} s of imports in all")
    print("  top-level imports by cumulative time (ms):")
    for _, cumulative, _, name in sorted((r for r in rows if r[2] == 0), key=lambda r: -r[1])[:TOP]:
        print(f"    {cumulative / 1e3:8.1f}  {name}")
    print("  modules by own time (ms):")
    for own, _, _, name in sorted(rows, key=lambda r: -r[0])[:TOP]:
        print(f"    {own / 1e3:8.1f}  {name}")
    names = {name for *_, name in rows}
    for package in NOT_FOR_SIMULATE:
        found = sorted(n for n in names if n == package or n.startswith(package + "."))
        # a module kept out is still listed once, as the failed import of its bare name (a few microseconds)
        loaded = [n for n in found if n != package] or [n for own, _, _, n in rows if n == package and own > 100]
        print(f"  {package}: {'IMPORTED (' + ', '.join(loaded[:3]) + ')' if loaded else 'not imported'}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs per warm timing (the median is shown)")
    parser.add_argument("--skip-cold", action="store_true", help="leave out the empty-cache first calls")
    parser.add_argument("--baseline", type=Path, help="another checkout to time alternately with this one")
    options = parser.parse_args()
    trees = {"this": ROOT}
    if options.baseline is not None:
        trees["baseline"] = options.baseline.resolve()
    for name, tree in trees.items():
        print(f"{name}: rubdyn from {tree / 'src'}")
    print(f"{sys.executable}; start [{load()}]")
    with tempfile.TemporaryDirectory(prefix="rubdyn-bench-") as scratch:
        out = Path(scratch)
        for tree in trees.values():
            run(tree, SIMULATE, out)  # fills the tree's numba cache if it is empty: the timings below are warm
        for tree in trees.values():
            import_profile(tree, out)
        print("help")
        timed("rubdyn --help", ["--help"], trees, out, options.repeat)
        for command in COMMANDS:
            timed(f"rubdyn {command} --help", [command, "--help"], trees, out, options.repeat)
        print("simulate, warm numba cache (second call)")
        timed("simulate", SIMULATE, trees, out, options.repeat)
        if not options.skip_cold:
            print("first call, empty numba cache")
            for label, args in (("simulate", SIMULATE), ("ramp", RAMP), ("hb", HB)):
                timed(label, args, trees, out, 1, cold=True)
    print(f"end [{load()}]")


if __name__ == "__main__":
    main()
