"""Benchmark: the cold start of ``amaps-mj simulate`` (a fresh process, the compile cache warm).

Times N fresh processes of ``python -m amaps_mj simulate --engine analytic --case K
--minutes 1 --out DIR/x.parquet --no-progress`` (wall, from the parent) and prints the
median and the best of them, then the ten heaviest imports of one more process under
``python -X importtime`` (cumulative time of each import that no other import made:
the start-up path's top level, which is where a needless import shows), and the
imports' own time summed per package.

``--baseline SRC`` also times the same command with the package taken from SRC (a
checkout of an older commit, e.g. ``git archive main | tar -x -C /tmp/base``), the two
interleaved run by run so that the machine's load falls on both alike, and prints the
ratio of the medians. One untimed run of each warms the numba disk cache first.

Run: ``.venv/bin/python benchmarks/bench_cold_start.py [--runs 5] [--baseline SRC]``
(prints only; no results file).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
COMMAND = ["-m", "amaps_mj", "simulate", "--engine", "analytic", "--case", "K",
           "--minutes", "1", "--no-progress", "--force"]


def _env(src: Path | None) -> dict[str, str]:
    env = dict(os.environ)
    if src is not None:  # sys.path comes before the editable install's finder
        env["PYTHONPATH"] = str(src) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def run_once(src: Path | None, out: Path, extra: tuple[str, ...] = ()) -> tuple[float, str]:
    """Wall time (s) of one fresh process, and its stderr."""
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, *extra, *COMMAND, "--out", str(out)],
                       capture_output=True, text=True, env=_env(src), cwd=src or ROOT)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise SystemExit(f"bench_cold_start: the command failed:\n{p.stderr}")
    return wall, p.stderr


def top_imports(stderr: str, n: int = 10) -> list[tuple[float, float, str]]:
    """(cumulative ms, self ms, module) of the n heaviest top-level imports in an
    ``-X importtime`` log."""
    rows = []
    for line in stderr.splitlines():
        if not line.startswith("import time:") or "[us]" in line:
            continue
        self_us, cum_us, name = line.removeprefix("import time:").split("|")
        if name.startswith("  "):  # imported by another import
            continue
        rows.append((int(cum_us) / 1e3, int(self_us) / 1e3, name.strip()))
    return sorted(rows, reverse=True)[:n]


def by_package(stderr: str) -> list[tuple[float, str]]:
    """(ms, package) of every import's own time summed per top-level package (whoever
    imported it), heaviest first: where the start-up time goes."""
    sums: dict[str, float] = {}
    for line in stderr.splitlines():
        if not line.startswith("import time:") or "[us]" in line:
            continue
        self_us, _, name = line.removeprefix("import time:").split("|")
        root = name.strip().split(".")[0]
        sums[root] = sums.get(root, 0.0) + int(self_us) / 1e3
    return sorted(((v, k) for k, v in sums.items()), reverse=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5, help="fresh processes per side")
    ap.add_argument("--baseline", type=Path, default=None,
                    help="a source tree of the version to compare against")
    args = ap.parse_args()
    sides = {"this tree": None}
    if args.baseline is not None:
        sides = {"baseline": args.baseline.resolve(), "this tree": None}
    walls: dict[str, list[float]] = {name: [] for name in sides}
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "x.parquet"
        for src in sides.values():
            run_once(src, out)  # warm the numba cache (and the OS file cache)
        for _ in range(args.runs):
            for name, src in sides.items():
                walls[name].append(run_once(src, out)[0])
        logs = {name: run_once(src, out, ("-X", "importtime"))[1]
                for name, src in sides.items()}
    print(f"cold start of: python {' '.join(COMMAND)} --out X  ({args.runs} fresh processes "
          f"each, interleaved; target under 1.0 s)")
    for name, w in walls.items():
        print(f"  {name:10s} median {statistics.median(w):.3f} s, best {min(w):.3f} s  "
              f"(all: {', '.join(f'{x:.2f}' for x in w)})")
    if args.baseline is not None:
        ratio = statistics.median(walls["baseline"]) / statistics.median(walls["this tree"])
        print(f"  speed-up (baseline median / this tree median): {ratio:.2f}x")
    for name, log in logs.items():
        print(f"\n{name}: the ten heaviest top-level imports (-X importtime, one process)")
        print(f"  {'cumulative ms':>13s} {'self ms':>8s}  module")
        for cum, own, mod in top_imports(log):
            print(f"  {cum:13.1f} {own:8.1f}  {mod}")
        packages = by_package(log)
        print(f"  all imports: {sum(v for v, _ in packages):.0f} ms; own time by package, ms: "
              + ", ".join(f"{k} {v:.0f}" for v, k in packages[:12]))


if __name__ == "__main__":
    main()
