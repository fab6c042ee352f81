"""The validation across releases of MuJoCo and of its MJX and Warp ports (``noxfile.py``):
one record per release, and the table of them (``reports/validation/releases.md``).

``run``: in a session's environment (one release of a package installed, beside the MuJoCo
release it is paired with), runs ``amaps-mj validate --quick --json --baseline BASELINE``
(``--engine ENGINE`` for a port) as a subprocess and writes a record (package, release,
the installed versions of the MuJoCo family, exit status, the JSON summary, or the last
error line when the command did not get as far as a summary: an import, an API the
release lacks) to ``OUT/PACKAGE-VERSION.json``. ``newest``: the newest release of a
package in the package index (pip's own resolver: ``pip install --dry-run --no-deps
--report -``). ``table``: the records of a folder as one markdown table (a row per
package and release) and a section per record: each engine, each check (pass/fail),
every metric beyond the baseline's tolerance.

The records are committed beside the table (``reports/validation/releases/``), so that
adding a release (``nox -s validate_newest``) re-renders the table with the earlier rows.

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

PACKAGES = {"mujoco": None, "mujoco-mjx": "mjx", "mujoco-warp": "warp"}
"""Package (distribution) -> the ``--engine`` it is validated as (None: every engine the
environment has, which is the C engine's alone in a session of the C package)."""
EARLIER = "earlier.md"
"""A part of the table kept from runs whose records were not kept (rendered last, as it
is), until their sessions run again."""
FAMILY = ("mujoco", "mujoco-mjx", "mujoco-warp", "warp-lang", "jax")
"""Distributions whose installed versions a record keeps."""


def _last_error(text: str) -> str:
    """The line that says what went wrong (a traceback's last line, or an amaps-mj line)."""
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    for ln in reversed(lines):
        if ln.startswith("amaps-mj: ") or "Error" in ln.split(":")[0]:
            return ln
    return lines[-1] if lines else ""


def _code_version() -> str | None:
    """The commit of the checkout the session runs in (``+dirty`` with local changes)."""
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None
    return head + ("+dirty" if dirty else "")


def record_path(out: Path, package: str, version: str) -> Path:
    return out / f"{package}-{version}.json"


def run(version: str, out: Path, baseline: Path, amaps_mj: str = "amaps-mj",
        package: str = "mujoco") -> dict:
    """Validate the installed ``package`` (``version``, as the session installed it) and
    write its record ``out/PACKAGE-VERSION.json`` (whole: a temporary name, then renamed);
    returns the record."""
    if package not in PACKAGES:
        raise ValueError(f"package must be one of {', '.join(PACKAGES)}, got {package!r}")
    out.mkdir(parents=True, exist_ok=True)
    engine = PACKAGES[package]
    cmd = [amaps_mj, "validate", "--quick", "--json", "--no-progress", "--baseline",
           str(baseline), "--out", str(Path("out/releases-runs") / f"{package}-{version}"),
           "--force"]
    if engine is not None:
        cmd += ["--engine", engine]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    try:
        summary = json.loads(p.stdout) if p.stdout.strip() else None
    except ValueError:
        summary = None
    from amaps_mj.engines.base import package_versions

    inst = package_versions(*FAMILY)
    rec = {"package": package, "version": version, "mujoco": inst.get("mujoco"),
           "installed": inst, "engine": engine or "all available", "code": _code_version(),
           "finished_utc": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
           "command": " ".join(cmd), "exit_status": p.returncode,
           "wall_s": wall, "summary": summary,
           "error": None if summary is not None else _last_error(p.stderr),
           "verdict_line": next((ln for ln in p.stderr.splitlines()
                                 if ln.startswith("amaps-mj: validate:")), None)}
    from amaps_mj.output import write_file

    path = record_path(out, package, version)
    write_file(path, json.dumps(rec, indent=1) + "\n")
    return rec


def newest(package: str, python: str = sys.executable) -> str:
    """The newest release of ``package`` that pip would install here (its resolver, with
    the index this environment uses; no install)."""
    p = subprocess.run([python, "-m", "pip", "install", "--dry-run", "--no-deps", "--quiet",
                        "--ignore-installed", "--report", "-", package],
                       capture_output=True, text=True)
    try:
        items = json.loads(p.stdout)["install"]
        return next(i["metadata"]["version"] for i in items
                    if i["metadata"]["name"].lower() == package.lower())
    except (ValueError, KeyError, StopIteration):
        raise RuntimeError(f"pip found no release of {package}: "
                           f"{_last_error(p.stderr) or 'no report'}") from None


def _vkey(v: str) -> tuple:
    return tuple(int(x) if x.isdigit() else 0 for x in v.split("."))


def _normalized(r: dict) -> dict:
    """A record with package and version (a record of the C engine written before the
    ports had rows holds only ``mujoco``)."""
    r = dict(r)
    r.setdefault("package", "mujoco")
    r.setdefault("version", r["mujoco"])
    return r


def load(folder: Path) -> list[dict]:
    """The records of a folder: package by package (C, MJX, Warp), newest release first."""
    recs = [_normalized(json.loads(p.read_text(encoding="utf-8")))
            for p in sorted(folder.glob("*.json"))]
    order = list(PACKAGES)
    recs.sort(key=lambda r: (order.index(r["package"]) if r["package"] in order else 99,
                             tuple(-x for x in _vkey(r["version"]))))
    return recs


def _beside(r: dict) -> str:
    """The MuJoCo (C) release a port's record ran beside."""
    inst = r.get("installed") or {}
    return inst.get("mujoco") or r.get("mujoco") or "-"


def table(folder: Path) -> str:
    """releases.md from the records of ``folder``."""
    recs = load(folder)
    L = ["# The validation across releases of MuJoCo, MJX and MuJoCo Warp", "",
         "Regenerate: `make releases` (nox: `validate_release`, `validate_mjx`, "
         "`validate_warp`, one virtualenv per release with that wheel beside the MuJoCo "
         "release it is paired with, then `amaps-mj validate --quick --json --baseline "
         "reports/validation/results.json`, with `--engine mjx` or `--engine warp` for a "
         "port), then `nox -s releases_table`. `make releases-newest` adds the newest "
         "release of each package in the package index (`nox -s validate_newest "
         "releases_table`). The records are in `reports/validation/releases/`. Quick "
         "mode: the finest steps of the full grid, the same windows and thresholds; the "
         "baseline is the committed full report (its tolerances: "
         "`amaps_mj/reports/baseline.py`). Wall times are of 2 cores shared with other "
         "jobs (informational).", "",
         "| package | release | beside MuJoCo | exit | engines | checks | "
         "beyond tolerance (regressions) | wall s | outcome |",
         "|---|---|---|---|---|---|---|---|---|"]
    for r in recs:
        s = r["summary"]
        head = f"| {r['package']} | {r['version']} | {_beside(r)} | {r['exit_status']} |"
        if s is None:
            L.append(f"{head} - | - | - | {r['wall_s']:.0f} | does not run: "
                     f"`{r['error']}` |")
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
        L.append(f"{head} {', '.join(eng)} | {checks['pass']} pass, {checks['fail']} fail "
                 f"| {len(moved)} ({nreg}) | {r['wall_s']:.0f} | {outcome} |")
    L.append("")
    for r in recs:
        s = r["summary"]
        L += [f"## {r['package']} {r['version']}", ""]
        inst = r.get("installed")
        if inst:
            L.append("Installed: " + ", ".join(f"{k} {v}" for k, v in inst.items())
                     + (f"; code {r['code']}" if r.get("code") else "")
                     + (f"; {r['finished_utc']}" if r.get("finished_utc") else "") + ".")
            L.append("")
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
    earlier = folder / EARLIER
    if earlier.is_file():
        L += ["## Earlier runs without records", "",
              earlier.read_text(encoding="utf-8").rstrip(), ""]
    return "\n".join(L)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="releases.py", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="what", required=True)
    r = sub.add_parser("run", help="validate the installed release and write its record")
    r.add_argument("--package", default="mujoco", choices=list(PACKAGES),
                   help="the package whose release is validated (default: mujoco)")
    r.add_argument("--version", help="its release, as the session installed it")
    r.add_argument("--mujoco", help="the same as --version (the earlier form, for the "
                   "C package)")
    r.add_argument("--out", type=Path, required=True)
    r.add_argument("--baseline", type=Path, required=True)
    r.add_argument("--amaps-mj", default="amaps-mj", help="the command to run")
    n = sub.add_parser("newest", help="print the newest release of a package in the index")
    n.add_argument("package", choices=list(PACKAGES))
    t = sub.add_parser("table", help="write the markdown table of a folder of records")
    t.add_argument("folder", type=Path)
    t.add_argument("markdown", type=Path)
    a = ap.parse_args(argv)
    if a.what == "run":
        version = a.version or a.mujoco
        if not version:
            print("releases.py: error: --version is required", file=sys.stderr)
            return 2
        rec = run(version, a.out, a.baseline, a.amaps_mj, a.package)
        print(f"{a.package} {version}: exit {rec['exit_status']}"
              + (f" ({rec['error']})" if rec["error"] else ""))
        return 0
    if a.what == "newest":
        try:
            print(newest(a.package))
        except RuntimeError as e:
            print(f"releases.py: error: {e}", file=sys.stderr)
            return 2
        return 0
    if not any(a.folder.glob("*.json")):
        print(f"releases.py: error: no release records (*.json) in {a.folder}",
              file=sys.stderr)
        return 2
    from amaps_mj.output import write_file

    write_file(a.markdown, table(a.folder) + "\n")
    print(f"wrote {a.markdown}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
