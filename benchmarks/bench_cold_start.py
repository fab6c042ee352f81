"""Benchmark: the cold start of ``amaps-mj simulate`` (a fresh process, the compile cache warm).

Times N fresh processes of ``python -m amaps_mj simulate --engine analytic --case K
--minutes 1 --out DIR/x.parquet --no-progress`` (wall, from the parent) and prints the
median and the best of them, then the ten heaviest imports of one more process under
``python -X importtime`` (cumulative time of each import that no other import made:
the start-up path's top level, which is where a needless import shows), and the
imports' own time summed per package.

``--baseline SRC`` also times the same command with the package taken from SRC (a
checkout of an older commit), ``--baseline-ref REF`` with the commit REF of this
repository (``git archive``), the two interleaved run by run so that the machine's load
falls on both alike, and prints the ratio of the medians. One untimed run of each warms
the compile caches first (numba's, and the native cache of :mod:`analytic._native`).

``--out FILE.md`` also writes the table and the import profile there (and FILE.json).
``make bench`` runs it against ``fcd5d74``, the last commit before the native cache.

Run: ``.venv/bin/python benchmarks/bench_cold_start.py [--runs 5] [--baseline SRC |
--baseline-ref REF] [--out benchmarks/results/cold_start.md]``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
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


def _archive(ref: str, into: Path) -> Path:
    """The tree of commit ``ref`` extracted into ``into`` (``git archive``)."""
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", ref], capture_output=True)
    if archive.returncode != 0:
        raise SystemExit(f"bench_cold_start: git archive {ref} failed: "
                         f"{archive.stderr.decode(errors='replace').strip()}")
    into.mkdir(parents=True)
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive.stdout, check=True)
    return into


def measure(sides: dict[str, Path | None], runs: int) -> dict:
    """Wall times of ``runs`` fresh processes per side, interleaved, and each side's
    import profile."""
    walls: dict[str, list[float]] = {name: [] for name in sides}
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "x.parquet"
        for src in sides.values():
            run_once(src, out)  # warm the compile caches (and the OS file cache)
        for _ in range(runs):
            for name, src in sides.items():
                walls[name].append(run_once(src, out)[0])
        logs = {name: run_once(src, out, ("-X", "importtime"))[1]
                for name, src in sides.items()}
    res = {"command": "python " + " ".join(COMMAND) + " --out X", "runs": runs,
           "load_average": list(os.getloadavg()), "machine": platform.processor()
           or platform.machine(), "cpus": os.cpu_count(), "sides": {}}
    for name, w in walls.items():
        packages = by_package(logs[name])
        res["sides"][name] = {
            "walls_s": w, "median_s": statistics.median(w), "best_s": min(w),
            "top_imports": [list(r) for r in top_imports(logs[name])],
            "imports_ms": sum(v for v, _ in packages),
            "own_ms_by_package": [[k, v] for v, k in packages[:12]]}
    if "baseline" in walls:
        res["speedup"] = (statistics.median(walls["baseline"])
                          / statistics.median(walls["this tree"]))
    return res


def render(res: dict) -> str:
    lines = [f"cold start of: {res['command']}  ({res['runs']} fresh processes each, "
             f"interleaved; target under 1.0 s; load average at the end "
             f"{', '.join(f'{x:.2f}' for x in res['load_average'])})", ""]
    if "baseline_ref" in res:
        lines[1:1] = [f"baseline: commit {res['baseline_ref']} of this repository"]
    for name, side in res["sides"].items():
        lines.append(f"  {name:10s} median {side['median_s']:.3f} s, best {side['best_s']:.3f} s"
                     f"  (all: {', '.join(f'{x:.2f}' for x in side['walls_s'])})")
    if "speedup" in res:
        lines.append(f"  speed-up (baseline median / this tree median): {res['speedup']:.2f}x")
    for name, side in res["sides"].items():
        lines += ["", f"{name}: the ten heaviest top-level imports (-X importtime, one process)",
                  f"  {'cumulative ms':>13s} {'self ms':>8s}  module"]
        lines += [f"  {cum:13.1f} {own:8.1f}  {mod}" for cum, own, mod in side["top_imports"]]
        lines.append(f"  all imports: {side['imports_ms']:.0f} ms; own time by package, ms: "
                     + ", ".join(f"{k} {v:.0f}" for k, v in side["own_ms_by_package"]))
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5, help="fresh processes per side")
    base = ap.add_mutually_exclusive_group()
    base.add_argument("--baseline", type=Path, default=None,
                      help="a source tree of the version to compare against")
    base.add_argument("--baseline-ref", default=None,
                      help="a commit of this repository to compare against (git archive)")
    ap.add_argument("--out", type=Path, default=None,
                    help="also write the results to this .md file (and .json beside it)")
    args = ap.parse_args()
    if args.out is not None and not args.out.parent.is_dir():
        raise SystemExit(f"bench_cold_start: no folder {args.out.parent} for --out")
    with tempfile.TemporaryDirectory() as tmp:
        baseline = args.baseline
        if args.baseline_ref is not None:
            baseline = _archive(args.baseline_ref, Path(tmp) / "baseline")
        sides = {"this tree": None}
        if baseline is not None:
            sides = {"baseline": baseline.resolve(), "this tree": None}
        res = measure(sides, args.runs)
    if args.baseline_ref is not None:
        res["baseline_ref"] = args.baseline_ref
    text = render(res)
    print(text, end="")
    if args.out is not None:
        ref = f" --baseline-ref {res['baseline_ref']}" if "baseline_ref" in res else ""
        header = ("# Cold start of `amaps-mj simulate`\n\nWritten by `python benchmarks/"
                  f"bench_cold_start.py{ref} --out {args.out}` (`make bench` runs it).\n\n```\n")
        for path, body in ((args.out, header + text + "```\n"),
                           (args.out.with_suffix(".json"), json.dumps(res, indent=2) + "\n")):
            tmp_path = path.with_name(path.name + ".tmp")
            tmp_path.write_text(body)
            os.replace(tmp_path, path)
        print(f"wrote {args.out} and {args.out.with_suffix('.json')}")


if __name__ == "__main__":
    main()
