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
children): on a loaded machine the wall time grows with the load while the
CPU time stays near what an idle machine takes. Runs this tree's rubdyn (its
``src`` first on ``PYTHONPATH``), or that of the checkout ``--tree`` (an older
version, to compare in the same conditions). About 2-4 minutes (the cold
calls compile the solver three times).

    python benchmarks/bench_cli.py
    python benchmarks/bench_cli.py --repeat 5 --skip-cold
    python benchmarks/bench_cli.py --tree ../rubdyn-0.1   # the same calls of another checkout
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


#: the environment of the timed processes: the rubdyn of ``--tree`` first on the path (`main` sets it)
ENV = dict(os.environ)


def run(args: list[str], out: Path, python: tuple[str, ...] = (), **env: str):
    """Run ``python [python...] -m rubdyn ARGS`` once (``env``: extra variables): (wall s, CPU s, the process)."""
    argv = [sys.executable, *python, "-m", "rubdyn", *(a.format(out=out) for a in args)]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(argv, env={**ENV, **env}, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if done.returncode not in (0, 1):
        raise SystemExit(f"rubdyn {' '.join(args)} failed ({done.returncode}):\n{done.stderr[-2000:]}")
    return wall, cpu, done


def timed(label: str, args: list[str], out: Path, repeat: int) -> None:
    walls, cpus = [], []
    for _ in range(repeat):
        wall, cpu, _ = run(args, out)
        walls.append(wall)
        cpus.append(cpu)
    print(
        f"  {label:<24} wall {statistics.median(walls):6.3f} s (min {min(walls):.3f})   "
        f"CPU {statistics.median(cpus):6.3f} s   [{load()}]"
    )


def import_profile(out: Path) -> None:
    """The ``-X importtime`` profile of a warm simulate: top-level and own times, and what must not be there."""
    print(f"import-time profile of a warm 'rubdyn simulate' [{load()}]")
    _, _, done = run(SIMULATE, out, python=("-X", "importtime"))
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


def cold(label: str, args: list[str], out: Path) -> None:
    with tempfile.TemporaryDirectory(prefix="rubdyn-numba-") as cache:
        wall, cpu, _ = run(args, out, NUMBA_CACHE_DIR=cache)
    print(f"  {label:<24} wall {wall:6.2f} s   CPU {cpu:6.2f} s   [{load()}]")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs per warm timing (the median is shown)")
    parser.add_argument("--skip-cold", action="store_true", help="leave out the empty-cache first calls")
    parser.add_argument("--tree", type=Path, default=ROOT, help="the checkout whose src/rubdyn to run")
    options = parser.parse_args()
    src = options.tree.resolve() / "src"
    ENV["PYTHONPATH"] = os.pathsep.join([str(src), *filter(None, [os.environ.get("PYTHONPATH")])])
    print(f"rubdyn from {src}, {sys.executable}")
    print(f"start [{load()}]")
    with tempfile.TemporaryDirectory(prefix="rubdyn-bench-") as scratch:
        out = Path(scratch)
        run(SIMULATE, out)  # fills the tree's numba cache if it is empty: the timings below are warm
        import_profile(out)
        print("help")
        timed("rubdyn --help", ["--help"], out, options.repeat)
        for command in COMMANDS:
            timed(f"rubdyn {command} --help", [command, "--help"], out, options.repeat)
        print("simulate, warm numba cache (second call)")
        timed("simulate", SIMULATE, out, options.repeat)
        if not options.skip_cold:
            print("first call, empty numba cache")
            cold("simulate", SIMULATE, out)
            cold("ramp", RAMP, out)
            cold("hb", HB, out)
    print(f"end [{load()}]")


if __name__ == "__main__":
    main()
