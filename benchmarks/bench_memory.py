"""Peak memory of ``amaps-mj simulate`` against the length of the run (the bounded-memory
requirement: max RSS flat from 60 minutes to 24 h of motion).

Runs ``amaps-mj simulate --case K --engine E --minutes M --json --no-progress --out F``
for each engine at 60 minutes and a long run (24 h of motion; the MuJoCo engine's long
run is set by ``--mujoco-long-hours``, 24 by default), each in a fresh wrapper process
that waits for it and reads ``resource.getrusage(RUSAGE_CHILDREN).ru_maxrss`` (the peak
resident set of the child, kB on Linux). Reports the peak RSS, the wall time, the sample
count and bytes per sample, and the ratio long / 60 min per engine. A flat memory profile
(a bounded-memory engine) gives a ratio near 1; an engine that keeps the whole trajectory
grows with the samples (about 260 bytes a sample analytic, 530 MuJoCo, before streaming).

Run: ``.venv/bin/python benchmarks/bench_memory.py [--mujoco-long-hours 6]``; writes
benchmarks/results/memory.json and .md. The output files go to a temporary folder that
is removed afterwards.
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
CLI = Path(sys.executable).with_name("amaps-mj")

_WRAPPER = r"""
import json, resource, subprocess, sys, time
t0 = time.perf_counter()
p = subprocess.run(sys.argv[1:], capture_output=True, text=True)
wall = time.perf_counter() - t0
ru = resource.getrusage(resource.RUSAGE_CHILDREN)
print(json.dumps({"rc": p.returncode, "maxrss_kb": ru.ru_maxrss, "wall_s": wall,
                  "stdout": p.stdout, "stderr": p.stderr[-2000:]}))
"""


def measure(engine: str, minutes: float, folder: Path) -> dict:
    """One run in a fresh wrapper process: peak RSS of the child, wall time, samples."""
    out = folder / f"{engine}_{minutes:g}.parquet"
    cmd = [str(CLI), "simulate", "--engine", engine, "--case", "K", "--minutes", f"{minutes:g}",
           "--json", "--no-progress", "--out", str(out)]
    w = subprocess.run([sys.executable, "-c", _WRAPPER, *cmd], capture_output=True, text=True,
                       check=True)
    rec = json.loads(w.stdout)
    if rec["rc"] != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({rec['rc']}): {rec['stderr']}")
    summary = json.loads(rec["stdout"])
    size = out.stat().st_size
    out.unlink()
    return {"engine": engine, "minutes": minutes, "maxrss_MB": rec["maxrss_kb"] / 1024.0,
            "wall_s": rec["wall_s"], "samples": summary["samples"], "file_bytes": size,
            "command": " ".join(["amaps-mj", *cmd[1:-2]])}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--long-hours", type=float, default=24.0,
                    help="long run of the analytic engine, hours of motion")
    ap.add_argument("--mujoco-long-hours", type=float, default=24.0,
                    help="long run of the MuJoCo engine, hours of motion")
    ap.add_argument("--engines", default="analytic,mujoco")
    args = ap.parse_args()
    runs = []
    with tempfile.TemporaryDirectory(prefix="bench_memory_") as tmp:
        for engine in args.engines.split(","):
            long_h = args.long_hours if engine == "analytic" else args.mujoco_long_hours
            for minutes in (60.0, 60.0 * long_h):
                rec = measure(engine, minutes, Path(tmp))
                print(f"{engine:8s} {minutes / 60:6.2f} h: {rec['maxrss_MB']:8.1f} MB peak RSS, "
                      f"{rec['samples']} samples, {rec['wall_s']:.1f} s wall", flush=True)
                runs.append(rec)
    ratios = {}
    for engine in args.engines.split(","):
        short, long_ = [r for r in runs if r["engine"] == engine]
        growth = (long_["maxrss_MB"] - short["maxrss_MB"]) * 1024 * 1024
        ratios[engine] = {
            "long_hours": long_["minutes"] / 60.0,
            "maxrss_ratio_long_over_60min": long_["maxrss_MB"] / short["maxrss_MB"],
            "extra_bytes_per_extra_sample": growth / (long_["samples"] - short["samples"]),
        }
    result = {"runs": runs, "ratios": ratios, "python": platform.python_version(),
              "machine": platform.machine(), "date": time.strftime("%Y-%m-%d")}
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "memory.json").write_text(json.dumps(result, indent=2) + "\n")
    lines = ["# Peak memory of `amaps-mj simulate --case K` against run length", "",
             "Peak resident set (max RSS) of each run, measured in a fresh wrapper process "
             "(`getrusage(RUSAGE_CHILDREN)`); `benchmarks/bench_memory.py`.", "",
             "| engine | motion | samples | peak RSS (MB) | wall (s) | file (MB) |",
             "|---|---|---|---|---|---|"]
    for r in runs:
        lines.append(f"| {r['engine']} | {r['minutes'] / 60:g} h | {r['samples']} | "
                     f"{r['maxrss_MB']:.1f} | {r['wall_s']:.1f} | {r['file_bytes'] / 1e6:.1f} |")
    lines += ["", "| engine | long run | peak RSS long / 60 min | extra bytes per extra sample |",
              "|---|---|---|---|"]
    for engine, q in ratios.items():
        lines.append(f"| {engine} | {q['long_hours']:g} h | "
                     f"{q['maxrss_ratio_long_over_60min']:.2f} | "
                     f"{q['extra_bytes_per_extra_sample']:.0f} |")
    lines += ["", "A bounded-memory run loop gives a ratio near 1 and a few bytes per extra "
              "sample; keeping the whole trajectory gives hundreds.", "",
              "What growth remains is per chunk, not per sample: the Parquet writer keeps "
              "each row group's metadata (one row group a chunk: 600 s of motion analytic, "
              "120 s MuJoCo, whose rows also have more columns) until the file is closed.", ""]
    (RESULTS / "memory.md").write_text("\n".join(lines))
    print(f"wrote {RESULTS / 'memory.md'} and memory.json")


if __name__ == "__main__":
    main()
