"""The validation across MuJoCo releases (``noxfile.py``): one record per release, and the
table of them (``reports/validation/releases.md``).

``run``: in a session's environment (one MuJoCo release installed), runs
``amaps-mj validate --quick --json --baseline BASELINE`` as a subprocess and writes a
record (release, exit status, the JSON summary, or the last error line when the command
did not get as far as a summary: an import, an API the release lacks) to
``OUT/mujoco-VERSION.json``. ``table``: the records of a folder as one markdown table per
release: each engine, each check (pass/fail), every metric beyond the baseline's tolerance.

Standard library only, and run as a file (``python amaps_mj/reports/releases.py ...``), so
that a release on which the package does not import still gets its record and its row.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path


def _last_error(text: str) -> str:
    """The line that says what went wrong (a traceback's last line, or an amaps-mj line)."""
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    for ln in reversed(lines):
        if ln.startswith("amaps-mj: ") or "Error" in ln.split(":")[0]:
            return ln
    return lines[-1] if lines else ""


def run(version: str, out: Path, baseline: Path, amaps_mj: str = "amaps-mj") -> dict:
    """Validate the installed MuJoCo (``version``, as the session installed it) and write
    its record ``out/mujoco-VERSION.json``; returns the record."""
    out.mkdir(parents=True, exist_ok=True)
    cmd = [amaps_mj, "validate", "--quick", "--json", "--no-progress", "--baseline",
           str(baseline), "--out", str(out / f"mujoco-{version}"), "--force"]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    try:
        summary = json.loads(p.stdout) if p.stdout.strip() else None
    except ValueError:
        summary = None
    rec = {"mujoco": version, "command": " ".join(cmd), "exit_status": p.returncode,
           "wall_s": wall, "summary": summary,
           "error": None if summary is not None else _last_error(p.stderr),
           "verdict_line": next((ln for ln in p.stderr.splitlines()
                                 if ln.startswith("amaps-mj: validate:")), None)}
    from amaps_mj.output import write_file

    write_file(out / f"mujoco-{version}.json", json.dumps(rec, indent=1) + "\n")
    return rec


def _vkey(v: str) -> tuple:
    return tuple(int(x) if x.isdigit() else 0 for x in v.split("."))


def table(folder: Path) -> str:
    """releases.md from the records of ``folder`` (newest release first)."""
    recs = [json.loads(p.read_text(encoding="utf-8"))
            for p in sorted(folder.glob("mujoco-*.json"))]
    recs.sort(key=lambda r: _vkey(r["mujoco"]), reverse=True)
    L = ["# The validation across MuJoCo releases", "",
         "Regenerate: `nox -s validate_release` (one session per release: a virtualenv with "
         "that mujoco wheel, then `amaps-mj validate --quick --json --baseline "
         "reports/validation/results.json`), then `nox -s releases_table`. Quick mode: the "
         "finest steps of the full grid, the same windows and thresholds; the baseline is "
         "the committed full report (its tolerances: `amaps_mj/reports/baseline.py`). Wall "
         "times are of 2 cores shared with other jobs (informational).", "",
         "| MuJoCo | exit | engines | checks | beyond tolerance (regressions) | wall s | "
         "outcome |", "|---|---|---|---|---|---|---|"]
    for r in recs:
        s = r["summary"]
        if s is None:
            L.append(f"| {r['mujoco']} | {r['exit_status']} | - | - | - | "
                     f"{r['wall_s']:.0f} | does not run: `{r['error']}` |")
            continue
        eng = s["results"]["engines"]
        checks = s["results"]["checks"]
        b = s["results"].get("baseline") or {}
        moved = b.get("moved", [])
        nreg = len(b.get("regressions", []))
        failed = checks.get("failed") or []
        outcome = ("pass" if r["exit_status"] == 0 else
                   f"fail: {', '.join(failed)}" if failed else
                   "fail: regressions (below)" if nreg else (r["verdict_line"] or "fail"))
        L.append(f"| {r['mujoco']} | {r['exit_status']} | {', '.join(eng)} | "
                 f"{checks['pass']} pass, {checks['fail']} fail | {len(moved)} ({nreg}) | "
                 f"{r['wall_s']:.0f} | {outcome} |")
    L.append("")
    for r in recs:
        s = r["summary"]
        L += [f"## MuJoCo {r['mujoco']}", ""]
        if s is None:
            L += [f"Exit status {r['exit_status']}; the command stopped before a summary:", "",
                  f"    {r['error']}", ""]
            continue
        v = s.get("versions", {})
        L += [f"Exit status {r['exit_status']}; MuJoCo {v.get('mujoco')}, numpy "
              f"{v.get('numpy')}, Python {v.get('python')}; validate wall "
              f"{s['wall_s']:.1f} s.", ""]
        for eng, e in s["results"]["engines"].items():
            fails = [k for k, c in e["checks"].items() if c["pass"] is False]
            L.append(f"- `{eng}`: {e['pass']} pass, {e['fail']} fail, {e['not_assessed']} "
                     "not assessed" + (f"; failed: {', '.join(fails)}" if fails else ""))
        if s["results"].get("findings_error"):
            L.append(f"- the C engine's build probes did not run: "
                     f"`{s['results']['findings_error']}`")
        b = s["results"].get("baseline")
        if b:
            L.append(f"- baseline: {b['compared']} metrics compared, {len(b['moved'])} beyond "
                     f"tolerance, {len(b['regressions'])} regression(s); state digests "
                     f"{b['digests']['same']} same, {b['digests']['changed']} changed; "
                     "not compared: "
                     f"{', '.join(b['engines_not_compared']) or 'none'}")
            if b["moved"]:
                L += ["", "| metric | baseline | now | change | regression |",
                      "|---|---|---|---|---|"]
                for m in b["moved"]:
                    f = (lambda x: f"{x:.4g}") if m["class"] != "check" else str
                    L.append(f"| `{m['metric']}` | {f(m['baseline'])} | {f(m['now'])} | "
                             f"{m['change']} | {'yes' if m['regression'] else 'no'} |")
        L.append("")
    return "\n".join(L)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="releases.py", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="what", required=True)
    r = sub.add_parser("run", help="validate the installed MuJoCo and write its record")
    r.add_argument("--mujoco", required=True, help="the release installed (its version)")
    r.add_argument("--out", type=Path, required=True)
    r.add_argument("--baseline", type=Path, required=True)
    r.add_argument("--amaps-mj", default="amaps-mj", help="the command to run")
    t = sub.add_parser("table", help="write the markdown table of a folder of records")
    t.add_argument("folder", type=Path)
    t.add_argument("markdown", type=Path)
    a = ap.parse_args(argv)
    if a.what == "run":
        rec = run(a.mujoco, a.out, a.baseline, a.amaps_mj)
        print(f"mujoco {a.mujoco}: exit {rec['exit_status']}"
              + (f" ({rec['error']})" if rec["error"] else ""))
        return 0
    if not any(a.folder.glob("mujoco-*.json")):
        print(f"releases.py: error: no mujoco-*.json records in {a.folder}", file=sys.stderr)
        return 2
    from amaps_mj.output import write_file

    write_file(a.markdown, table(a.folder) + "\n")
    print(f"wrote {a.markdown}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
