"""Benchmark: how fast the ``rubdyn`` command answers, each call in a fresh process.

Prints, with the machine load (`os.getloadavg`) beside each time:

- the first call and the second call of ``simulate``, ``sweep`` (five
  speeds), ``hb`` (a short branch), ``ramp`` and ``event`` (short
  durations): the first with an empty temporary ``NUMBA_CACHE_DIR`` of its
  own (cold: every kernel compiled), the second with the cache the first
  filled (warm), so the source tree's cache is left as it is. Beside each:
  the seconds numba spent compiling and the number of compiles, all and of
  rubdyn's own kernels, counted by listeners on numba's ``numba:compile``
  event in the process (a kernel loaded from the cache is not compiled, so a
  warm call that compiles anything is a cache miss);
- with ``--shared``, the same calls in turn on one cache, empty before the
  first: the compiling left to a command after the others (the kernels
  they share are in the cache by then);
- with ``--kernels``, for each cold call of this tree, rubdyn's kernels by
  the compile time spent in them (numba's own helpers are counted in the
  kernel that called them), with their number of specialisations;
- with ``--imports``, an import-time profile of a warm ``simulate``
  (``python -X importtime``): the top-level imports with the largest
  cumulative time, the modules with the largest own time, and whether Dask,
  distributed or the harmonic-balance modules were imported (a warm simulate
  needs none of them), and the time of ``rubdyn --help`` and of every
  command's help.

Every time is the wall time of the whole process (the median of
``--repeat`` runs for the warm calls) and its CPU time (user + system): on a
loaded machine the wall time grows with the load, the CPU time much less.
Runs this tree's rubdyn (its ``src`` first on ``PYTHONPATH``). With
``--baseline CHECKOUT`` every call runs that checkout's rubdyn too,
alternating the two call by call so that both see the same load, and prints
the ratio (this tree / baseline). The first calls compile the solver several
times: some 3-5 minutes per tree on 2 cores, ``--quick`` (``simulate`` and
``event``, one warm run) about a third of it.

    python benchmarks/bench_cli.py
    python benchmarks/bench_cli.py --quick --kernels
    python benchmarks/bench_cli.py --commands simulate,hb --repeat 5
    python benchmarks/bench_cli.py --baseline ../rubdyn-0.1   # before/after, in the same run
"""

from __future__ import annotations

import argparse
import json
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
EXAMPLES = ROOT / "examples"  # the configs come from this checkout, whatever the tree timed
HELP_COMMANDS = ("simulate", "modes", "sweep", "reproduce", "study", "plot-study", "hb", "ramp", "event")
#: the calls timed; ``{out}`` is a scratch folder
CALLS = {
    "simulate": ["simulate", str(EXAMPLES / "paper.toml"), "--speed", "0.75", "--out", "{out}/run.nc"],
    "sweep": [
        "sweep",
        str(EXAMPLES / "coupled.toml"),
        *("--start", "0.8", "--stop", "1.2", "--step", "0.1"),
        *("--out", "{out}/sweep.nc"),
    ],
    "hb": ["hb", str(EXAMPLES / "coupled.toml"), "--start", "0.5", "--stop", "1.0", "--out", "{out}/hb.nc"],
    "ramp": [
        "ramp",
        str(EXAMPLES / "paper.toml"),
        *("--profile", "linear", "--start", "1.0", "--stop", "0.9", "--rate", "0.01"),
        *("--out", "{out}/ramp.nc"),
    ],
    "event": ["event", str(EXAMPLES / "windmilling_event.toml"), "--duration", "2", "--out", "{out}/event.nc"],
}
QUICK = ("simulate", "event")
#: the process timed: ``rubdyn ARGS`` under a listener on numba's compile events, which writes every compile
#: (function, argument types, depth, its own seconds: its callees' compiles taken out) as JSON to the file
#: named by ``$BENCH_COMPILES`` when the process exits
LISTENED = r"""
import atexit, json, os, sys, time
from numba.core import event

compiles, stack = [], []

class Listener(event.Listener):
    def on_start(self, ev):
        stack.append([time.perf_counter(), 0.0])

    def on_end(self, ev):
        started, callees = stack.pop()
        seconds = time.perf_counter() - started
        if stack:
            stack[-1][1] += seconds
        func = ev.data["dispatcher"].py_func
        compiles.append([func.__module__ + "." + func.__qualname__, str(ev.data["args"]), len(stack), seconds - callees])

event.register("numba:compile", Listener())
def write():
    with open(os.environ["BENCH_COMPILES"], "w") as f:
        json.dump(compiles, f)

atexit.register(write)
sys.argv = ["rubdyn", *sys.argv[1:]]
from rubdyn.cli import main

main()
"""
#: what a warm simulate must not import
NOT_FOR_SIMULATE = ("dask", "distributed", "rubdyn.hb")
TOP = 15  # rows of each import table
KERNEL_ROWS = 12  # rows of each kernel table
IMPORT_LINE = re.compile(r"^import time:\s+(\d+) \|\s+(\d+) \| (\s*)(\S+)\s*$")


def load() -> str:
    one, five, fifteen = os.getloadavg()
    return f"load {one:.2f} {five:.2f} {fifteen:.2f} ({os.cpu_count()} cores)"


def environment(tree: Path, **extra: str) -> dict[str, str]:
    """The environment of a timed process: the rubdyn of ``tree`` first on the path, and ``extra``."""
    path = os.pathsep.join([str(tree / "src"), *filter(None, [os.environ.get("PYTHONPATH")])])
    return {**os.environ, "PYTHONPATH": path, **extra}


def run(tree: Path, args: list[str], out: Path, python: tuple[str, ...] = ("-m", "rubdyn"), **env: str):
    """Run ``python PYTHON... ARGS`` with the rubdyn of ``tree`` once: (wall s, CPU s, the process)."""
    argv = [sys.executable, *python, *(a.format(out=out) for a in args)]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(argv, env=environment(tree, **env), capture_output=True, text=True, check=False)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if done.returncode not in (0, 1):
        raise SystemExit(f"rubdyn {' '.join(args)} failed ({done.returncode}):\n{done.stderr[-2000:]}")
    return wall, cpu, done


class Call:
    """One ``rubdyn`` call under the compile listener: wall and CPU seconds, and the compiles it made."""

    def __init__(self, tree: Path, args: list[str], out: Path, cache: Path) -> None:
        record = out / "compiles.json"
        self.wall, self.cpu, _ = run(
            tree, args, out, ("-c", LISTENED), NUMBA_CACHE_DIR=str(cache), BENCH_COMPILES=str(record)
        )
        self.load = load()
        self.compiles = json.loads(record.read_text())
        record.unlink()

    @property
    def compile_seconds(self) -> float:
        return sum(own for *_, own in self.compiles)

    @property
    def kernels(self) -> list:
        """The compiles of rubdyn's own functions (the rest are numba's helpers: typed ``len``, ``np.empty``...)."""
        return [c for c in self.compiles if c[0].startswith("rubdyn.")]


def first_calls(commands, trees: dict[str, Path], out: Path, repeat: int) -> dict[str, dict[str, list]]:
    """Every command of every tree cold (its own empty cache) then warm (``repeat`` times, on that cache),
    alternating the trees call by call: ``{command: {tree: [cold, warm...]}}``."""
    calls: dict[str, dict[str, list]] = {}
    for command in commands:
        calls[command] = {name: [] for name in trees}
        with tempfile.TemporaryDirectory(prefix="rubdyn-numba-") as scratch:
            caches = {name: Path(scratch) / name for name in trees}
            for _ in range(1 + repeat):
                for name, tree in trees.items():
                    calls[command][name].append(Call(tree, CALLS[command], out, caches[name]))
    return calls


def shared_calls(commands, trees: dict[str, Path], out: Path) -> dict[str, dict[str, list]]:
    """The commands in turn on one cache per tree, empty before the first: what a new user meets when the
    commands share kernels (`first_calls`' layout, the call after the command's own being its warm one)."""
    calls: dict[str, dict[str, list]] = {command: {name: [] for name in trees} for command in commands}
    with tempfile.TemporaryDirectory(prefix="rubdyn-numba-") as scratch:
        for command in commands:
            for _ in range(2):
                for name, tree in trees.items():
                    calls[command][name].append(Call(tree, CALLS[command], out, Path(scratch) / name))
    return calls


def table(calls: dict[str, dict[str, list]]) -> None:
    """One row per command and tree: cold and warm (median) wall and CPU, compile seconds and counts."""
    print(
        f"  {'command':<9} {'tree':<8} {'cold s':>7} {'CPU':>6} {'compile':>7} {'compiles':>8} {'kernels':>7}"
        f" {'warm s':>7} {'CPU':>6} {'warm compiles':>13}   load after the cold call"
    )
    for command, trees in calls.items():
        label = command
        for name, (cold, *warm) in trees.items():
            wall = statistics.median(c.wall for c in warm)
            cpu = statistics.median(c.cpu for c in warm)
            missed = max(len(c.compiles) for c in warm)
            print(
                f"  {label:<9} {name:<8} {cold.wall:7.2f} {cold.cpu:6.2f} {cold.compile_seconds:7.2f}"
                f" {len(cold.compiles):8d} {len(cold.kernels):7d} {wall:7.2f} {cpu:6.2f} {missed:13d}   [{cold.load}]"
            )
            label = ""
        if "baseline" in trees:
            (cold, *warm), (cold0, *warm0) = trees["this"], trees["baseline"]
            ratios = (
                cold.wall / cold0.wall,
                cold.cpu / cold0.cpu,
                cold.compile_seconds / max(cold0.compile_seconds, 1e-9),
                statistics.median(c.wall for c in warm) / statistics.median(c.wall for c in warm0),
                statistics.median(c.cpu for c in warm) / statistics.median(c.cpu for c in warm0),
            )
            print(
                f"  {'':<9} {'ratio':<8} {ratios[0]:7.2f} {ratios[1]:6.2f} {ratios[2]:7.2f} {'':>8} {'':>7}"
                f" {ratios[3]:7.2f} {ratios[4]:6.2f}   (this / baseline)"
            )


def kernel_table(command: str, cold: Call) -> None:
    """rubdyn's kernels of a cold call by compile time, numba's helpers counted in the kernel that called them."""
    seconds: dict[str, float] = {}
    variants: dict[str, set] = {}
    owners: dict[int, str] = {}  # depth -> the kernel a compile at that depth counts in
    for name, args, depth, own in reversed(cold.compiles):  # a compile ends after its callees': callers first
        owner = name if name.startswith("rubdyn.") else owners.get(depth - 1, name)
        owners[depth] = owner
        seconds[owner] = seconds.get(owner, 0.0) + own
        if name.startswith("rubdyn."):
            variants.setdefault(name, set()).add(args)
    print(f"  {command}: {len(variants)} kernels, {len(cold.kernels)} compiles, {cold.compile_seconds:.2f} s")
    for name, own in sorted(seconds.items(), key=lambda item: -item[1])[:KERNEL_ROWS]:
        count = len(variants.get(name, ()))
        print(f"    {own:6.2f} s  {count:2d} x  {name}")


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


def timed(label: str, args: list[str], trees: dict[str, Path], out: Path, repeat: int) -> None:
    """Time ``rubdyn ARGS`` ``repeat`` times per tree, alternating the trees."""
    times: dict[str, list[tuple[float, float]]] = {name: [] for name in trees}
    for _ in range(repeat):
        for name, tree in trees.items():
            wall, cpu, _ = run(tree, args, out)
            times[name].append((wall, cpu))
    report(label, times)


def import_profile(tree: Path, out: Path) -> None:
    """The ``-X importtime`` profile of a warm simulate: top-level and own times, and what must not be there."""
    print(f"import-time profile of a warm 'rubdyn simulate' of {tree} [{load()}]")
    _, _, done = run(tree, CALLS["simulate"], out, ("-X", "importtime", "-m", "rubdyn"))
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
    parser.add_argument("--commands", help=f"comma-separated, of {', '.join(CALLS)} (default: all)")
    parser.add_argument("--quick", action="store_true", help=f"only {' and '.join(QUICK)}, one warm run")
    parser.add_argument("--repeat", type=int, default=3, help="warm runs per command and tree (the median is shown)")
    parser.add_argument("--kernels", action="store_true", help="the kernels each cold call of this tree compiled")
    parser.add_argument("--shared", action="store_true", help="the commands in turn on one cache, too")
    parser.add_argument("--imports", action="store_true", help="an import-time profile and the help of every command")
    parser.add_argument("--baseline", type=Path, help="another checkout to time alternately with this one")
    options = parser.parse_args()
    commands = options.commands.split(",") if options.commands else list(QUICK if options.quick else CALLS)
    unknown = sorted(set(commands) - set(CALLS))
    if unknown:
        parser.error(f"unknown command(s) {', '.join(unknown)}: choose from {', '.join(CALLS)}")
    repeat = 1 if options.quick else options.repeat
    trees = {"this": ROOT}
    if options.baseline is not None:
        trees["baseline"] = options.baseline.resolve()
    for name, tree in trees.items():
        print(f"{name}: rubdyn from {tree / 'src'}")
    print(f"{sys.executable}; start [{load()}]")
    with tempfile.TemporaryDirectory(prefix="rubdyn-bench-") as scratch:
        out = Path(scratch)
        if options.imports:
            for tree in trees.values():
                run(tree, CALLS["simulate"], out)  # fills the tree's numba cache if it is empty: the profile is warm
                import_profile(tree, out)
            print("help")
            timed("rubdyn --help", ["--help"], trees, out, options.repeat)
            for command in HELP_COMMANDS:
                timed(f"rubdyn {command} --help", [command, "--help"], trees, out, options.repeat)
        print(f"first call (cold: an empty numba cache) and second call (warm: the median of {repeat})")
        calls = first_calls(commands, trees, out, repeat)
        table(calls)
        if options.shared:
            print(f"the commands in turn on one numba cache, empty before {commands[0]} (each call once, then again)")
            table(shared_calls(commands, trees, out))
        if options.kernels:
            print("kernels compiled by the cold calls of this tree (own compile seconds, specialisations)")
            for command, per_tree in calls.items():
                kernel_table(command, per_tree["this"][0])
    print(f"end [{load()}]")


if __name__ == "__main__":
    main()
