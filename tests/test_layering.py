"""The package layering, from the import graph.

- ``analytic/`` never imports MuJoCo or ``amaps_mj`` (it is the independent reference the
  MuJoCo side is held against): every import statement of every module, at any depth
  (inside functions and ``if`` blocks too), and, at run time, importing every analytic
  module leaves neither in ``sys.modules``.
- Library code never imports the command line: no module of ``amaps_mj`` other than
  ``cli.py``, ``cli_common.py``, ``__main__.py`` (``python -m amaps_mj``) and
  ``commands/*`` imports ``amaps_mj.commands``, ``amaps_mj.cli`` or
  ``amaps_mj.cli_common``.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CLI_FILES = ("amaps_mj/cli.py", "amaps_mj/cli_common.py", "amaps_mj/__main__.py")
ANALYTIC = sorted((ROOT / "analytic").rglob("*.py"))
LIBRARY = sorted(p for p in (ROOT / "amaps_mj").rglob("*.py")
                 if p.relative_to(ROOT).as_posix() not in CLI_FILES
                 and "commands" not in p.relative_to(ROOT / "amaps_mj").parts)
CLI_MODULES = ("amaps_mj.commands", "amaps_mj.cli", "amaps_mj.cli_common")
IMPORT_FUNCS = ("import_module", "__import__")


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imported_modules(path: Path) -> set[str]:
    """Absolute names of every module an import in ``path`` can load: ``import a.b``
    gives a.b; ``from a import b`` gives a and a.b (b may be a module); relative imports
    are resolved against the file's package; ``importlib.import_module("x")`` and
    ``__import__("x")`` with a literal name count too. Any depth of the tree."""
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module
            if mod:
                out.add(mod)
            out.update(f"{mod}.{a.name}" if mod else a.name for a in node.names
                       if a.name != "*")
        elif isinstance(node, ast.Call):
            f = node.func
            fname = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", None)
            if (fname in IMPORT_FUNCS and node.args and isinstance(node.args[0], ast.Constant)
                    and isinstance(node.args[0].value, str)):
                out.add(node.args[0].value)
    return out


def is_under(mod: str, prefixes) -> bool:
    return any(mod == p or mod.startswith(p + ".") for p in prefixes)


def test_the_import_parser_sees_nested_relative_and_dynamic_imports(tmp_path,
                                                                    monkeypatch):
    """The checks below can fail: the parser finds an import inside a function, a
    relative one and a literal importlib call (a file written under tmp_path)."""
    pkg = tmp_path / "analytic"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    f = pkg / "mod.py"
    f.write_text("import math\n\ndef g():\n    if True:\n        import mujoco.mjx\n"
                 "    from .. import amaps_mj\n    from .sub import x\n"
                 "    importlib.import_module('amaps_mj.cli')\n")
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    assert imported_modules(f) == {"math", "mujoco.mjx", "amaps_mj", "analytic.sub",
                                   "analytic.sub.x", "amaps_mj.cli"}
    assert is_under("mujoco.mjx", ("mujoco",)) and not is_under("mujocox", ("mujoco",))


@pytest.mark.parametrize("path", ANALYTIC, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_analytic_never_imports_mujoco_or_amaps_mj(path):
    bad = sorted(m for m in imported_modules(path)
                 if is_under(m, ("mujoco", "mujoco_warp", "amaps_mj")))
    assert not bad, f"{path.relative_to(ROOT)} imports {', '.join(bad)}"


def test_importing_every_analytic_module_loads_no_mujoco_and_no_amaps_mj():
    names = [module_name(p) for p in ANALYTIC]
    code = ("import importlib, sys\n"
            f"for n in {names!r}:\n    importlib.import_module(n)\n"
            "bad = sorted(m for m in sys.modules if m.split('.')[0] in "
            "('mujoco', 'mujoco_warp', 'amaps_mj'))\n"
            "print(','.join(bad))\n")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "", f"loaded: {out.stdout.strip()}"


@pytest.mark.parametrize("path", LIBRARY, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_library_code_never_imports_the_cli(path):
    bad = sorted(m for m in imported_modules(path) if is_under(m, CLI_MODULES))
    assert not bad, f"{path.relative_to(ROOT)} imports {', '.join(bad)}"
