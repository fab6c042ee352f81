"""Shared helpers of the two public reports (``amaps-mj reproduce``, ``amaps-mj validate``).

Principle: a report is computed once into a JSON-serialisable ``results`` dict, and the
Markdown is *rendered from that dict only* (:func:`render` of each report module). Every
number printed goes through :func:`fmt`, so a test can re-render the Markdown from the
JSON file and trace each number in it to the JSON value it prints (tests/report_trace.py).

Parallel runs: :func:`run_tasks` maps picklable top-level functions over keyword sets on a
``ProcessPoolExecutor`` (both cores by default), with one rich progress bar weighted by
each task's estimated cost (elapsed time and an ETA from the cost done so far).
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from analytic.errors import AmapsError


@dataclass
class Task:
    """One unit of work: ``fn(**kwargs)`` in a worker process, keyed by ``key``.

    ``cost`` is a rough estimate in seconds (used for ordering and the progress bar).
    """

    key: str
    fn: Callable
    kwargs: dict = field(default_factory=dict)
    cost: float = 1.0


def default_workers() -> int:
    """Both cores of the project's 2-core target machine: min(2, os.cpu_count())."""
    return max(1, min(2, os.cpu_count() or 1))


def run_tasks(tasks: list[Task], workers: int | None = None, progress: bool = True,
              description: str = "runs", console=None) -> dict:
    """Run the tasks (largest estimated cost first) and return {key: result}.

    workers = 1 runs in this process (no pool), useful for debugging.
    """
    from concurrent.futures import ProcessPoolExecutor, as_completed  # not at CLI start-up

    from amaps_mj.progress import progress_bar

    workers = default_workers() if workers is None else max(1, int(workers))
    order = sorted(tasks, key=lambda t: -t.cost)
    total = sum(t.cost for t in order)
    out: dict = {}
    with progress_bar(console, "{task.fields[done]}/{task.fields[n]} runs",
                      enabled=progress, transient=False) as bar:
        tid = bar.add_task(description, total=total, done=0, n=len(order))
        if workers == 1:
            for i, t in enumerate(order):
                out[t.key] = t.fn(**t.kwargs)
                bar.update(tid, advance=t.cost, done=i + 1)
        else:
            with ProcessPoolExecutor(max_workers=workers) as pool:
                futs = {pool.submit(t.fn, **t.kwargs): t for t in order}
                for i, fut in enumerate(as_completed(futs)):
                    t = futs[fut]
                    out[t.key] = fut.result()
                    bar.update(tid, advance=t.cost, done=i + 1)
    return out


# --------------------------------------------------------------------------- numbers
def fmt(x, digits: int = 3, kind: str = "g") -> str:
    """Format one number for a report: ``kind`` 'g' (significant digits), 'f' (fixed
    decimals) or 'e' (scientific); None and non-finite values print as '-'."""
    if x is None:
        return "-"
    if isinstance(x, (bool, np.bool_)):
        return "yes" if x else "no"
    x = float(x)
    if not math.isfinite(x):
        return "-"
    if kind == "f":
        return f"{x:.{digits}f}"
    if kind == "e":
        return f"{x:.{max(digits - 1, 0)}e}"
    s = f"{x:.{digits}g}"
    if "e" in s:  # keep 'g' readable: 1e-05 -> 1.0e-05
        s = f"{x:.{max(digits - 1, 0)}e}"
    return s


def clean_json(x):
    """A JSON-safe copy: numpy scalars/arrays to Python, NaN/inf to None, tuples to lists."""
    if isinstance(x, dict):
        return {str(k): clean_json(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [clean_json(v) for v in x]
    if isinstance(x, np.ndarray):
        return clean_json(x.tolist())
    if isinstance(x, (np.bool_, bool)):
        return bool(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        x = float(x)
        return x if math.isfinite(x) else None
    return x


def write_json(path: Path, obj) -> None:
    path.write_text(json.dumps(clean_json(obj), indent=1) + "\n", encoding="utf-8")


# --------------------------------------------------------------------------- tables
def write_report_files(res: dict, out_dir: Path, figures: Callable, render: Callable) -> dict:
    """Write the figures, results.json and README.md (rendered from the JSON as written,
    the exact values a reader can check) into out_dir; return the file paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    names = figures(res, out_dir)
    write_json(out_dir / "results.json", res)
    loaded = json.loads((out_dir / "results.json").read_text(encoding="utf-8"))
    (out_dir / "README.md").write_text(render(loaded), encoding="utf-8")
    return {"markdown": out_dir / "README.md", "json": out_dir / "results.json",
            "figures": [out_dir / n for n in names]}


# ---------------------------------------------------------------------- output folders
QUICK_ROOT = Path("out/reports-quick")
"""Where a ``--quick`` run writes by default: ``out/reports-quick/<folder>``, never into
the committed full reports."""


def _repo_root() -> Path | None:
    """The source checkout holding this package (an editable install), if any."""
    root = Path(__file__).resolve().parents[2]
    return root if (root / "pyproject.toml").is_file() and (root / "reports").is_dir() else None


def committed_report_dirs(folders: Iterable[str]) -> list[Path]:
    """The committed full-report folders (e.g. 'reports/paper'), resolved both against the
    working directory and against the source checkout."""
    bases = [Path.cwd()] + ([r] if (r := _repo_root()) is not None else [])
    return [(b / f).resolve() for f in folders for b in bases]


def _holds_full_report(path: Path) -> bool:
    try:
        res = json.loads((path / "results.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return isinstance(res, dict) and res.get("mode") == "full"


def _check_writable_folder(out: Path) -> None:
    """Refuse (one line, before any run) an --out that is a file, or whose nearest
    existing folder cannot be written: the report's results would be lost after it ran."""
    if out.exists() and not out.is_dir():
        raise AmapsError(f"--out {out} is a file; give a folder")
    folder = next((a for a in [out.absolute(), *out.absolute().parents] if a.exists()), None)
    if folder is None or not folder.is_dir():
        raise AmapsError(f"--out {out}: {folder} is not a folder")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise AmapsError(f"--out {out}: cannot write into {folder}")


def report_out_dir(out: Path | None, quick: bool, default: str,
                   committed: Iterable[str]) -> Path:
    """The folder a report writes to, checked before the first run.

    Full runs default to ``default`` (a committed report folder). A ``--quick`` run
    defaults to ``QUICK_ROOT / Path(default).name`` and is refused (one AmapsError line)
    when ``out`` is, or lies inside, a committed report folder, or holds the results.json
    of a full run: a quick run never overwrites a full report."""
    if out is None:
        return QUICK_ROOT / Path(default).name if quick else Path(default)
    _check_writable_folder(Path(out))
    if not quick:
        return out
    target = out.resolve()
    for d in committed_report_dirs(committed):
        if target == d or d in target.parents:
            raise AmapsError(f"--quick does not write into the committed full report folder "
                             f"{out}; leave out --out (quick default: "
                             f"{QUICK_ROOT / Path(default).name}) or choose another folder")
    if _holds_full_report(out):
        raise AmapsError(f"--quick does not overwrite the full report in {out} "
                         "(its results.json is a full run); choose another --out")
    return out


def json_summary(name: str, res: dict, files: dict, key_results: dict) -> dict:
    """The ``--json`` summary of a report run: what ran, where the files are, key results."""
    runs = res["runs"]
    kinds: dict[str, int] = {}
    for k in runs:
        kinds[k.split("/")[0]] = kinds.get(k.split("/")[0], 0) + 1
    return {"report": name, "mode": res["mode"], "command": res["command"],
            "wall_s": res["wall_s"], "workers": res["workers"],
            "runs": {"total": len(runs), "by_kind": kinds},
            "settings": res["settings"],
            "files": {"out_dir": str(Path(files["markdown"]).parent),
                      "markdown": str(files["markdown"]), "json": str(files["json"]),
                      "figures": [str(f) for f in files["figures"]]},
            "results": key_results, "versions": res["versions"]}


def md_table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


# ------------------------------------------------------------------------- provenance
def versions() -> dict:
    """Versions of Python and the libraries the results depend on (the keys a report has
    always recorded; see :func:`amaps_mj.versions.versions`)."""
    from amaps_mj.versions import versions as library_versions  # importlib.metadata

    v = library_versions()
    return {k: v[k] for k in ("python", "mujoco", "numpy", "scipy", "numba", "CyRK",
                              "matplotlib", "platform", "cpus")}


def command_line() -> str:
    """The command that produced this report (amaps-mj ... as typed, best effort)."""
    args = sys.argv[1:]
    prog = Path(sys.argv[0]).name if sys.argv else "amaps-mj"
    if prog in ("amaps-mj", "__main__.py", "cli.py"):
        prog = "amaps-mj"
    return " ".join([prog, *args]) if prog == "amaps-mj" else "amaps-mj " + " ".join(args)


class Timer:
    def __enter__(self):
        self.t0 = time.perf_counter()
        return self

    def __exit__(self, *exc):
        self.s = time.perf_counter() - self.t0


def provenance_lines(res: dict, regen: str) -> list[str]:
    """The 'how to regenerate / how long / versions' lines of a report."""
    v = res["versions"]
    return [
        f"Regenerate: `{regen}` (this run: `{res['command']}`, mode **{res['mode']}**, "
        f"{fmt(res['wall_s'], 3)} s wall on {fmt(res['workers'], 1)} worker processes, "
        f"{res['date']}).",
        "",
        f"Versions: Python {v['python']}, MuJoCo {v['mujoco']}, numpy {v['numpy']}, "
        f"scipy {v['scipy']}, numba {v['numba']}, CyRK {v['CyRK']}, "
        f"matplotlib {v['matplotlib']}; `{v['platform']}`.",
    ]


def savefig(fig, path: Path, dpi: float | str = 100, tight: bool = True) -> None:
    """Save a small PNG (100 dpi, or ``"figure"`` for the figure's own) and close it;
    ``tight=False`` keeps a layout the caller already set (e.g. room for a figure legend)."""
    if tight:
        fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    import matplotlib.pyplot as plt

    plt.close(fig)


def pyplot():
    """matplotlib.pyplot with the Agg backend (no display) and the testbed's figure style
    (:mod:`amaps_mj.reports.style`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from amaps_mj.reports import style

    style.apply()
    return plt
