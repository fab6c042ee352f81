"""The validation against each release of MuJoCo and of its MJX and Warp ports
(``pip install -e ".[releases]"``; ``make releases``, ``make releases-newest``).

    nox -s validate_release            # every MuJoCo (C) release below, one virtualenv each
    nox -s "validate_release(mujoco='4.0.1')"
    nox -s validate_mjx validate_warp  # the MJX and Warp releases, each beside its MuJoCo
    nox -s validate_newest             # the newest release of each package in the index
    nox -s releases_table              # reports/validation/releases.md from the records

Each validation session installs the project (editable) and then the release's wheels
(from the package index; pip warns when they are outside pyproject's range, which is the
point) and runs ``amaps-mj validate --quick --json --baseline
reports/validation/results.json`` (``--engine mjx`` / ``--engine warp`` for a port)
through ``amaps_mj/reports/releases.py``: a record in reports/validation/releases/, kept
when the release does not even import, and committed, so that the table keeps the earlier
rows when one release is added. Virtualenvs are reused (``-R`` is the default here).

``validate_newest`` asks the package index for the newest release of the package
(``releases.py newest``: pip's resolver, no install) and pairs a port's newest release
with MuJoCo's newest, as a fresh install of the extra does.
"""

from __future__ import annotations

import nox

nox.options.reuse_venv = "yes"
nox.options.sessions = ["validate_release", "validate_mjx", "validate_warp",
                        "releases_table"]

RELEASES = ("4.2.0", "4.1.0", "4.0.1", "4.0.0", "3.17.0", "3.3.7")
"""MuJoCo (C) releases: the newest, the one the reports were first written with (4.0.1),
the oldest that passes (4.0.0: bitwise the states of 4.1.0), the last 3.x and an older
one, which fail: their RK4 is second order in the attitude of a ball joint (the 4.0
release brought RK4 for ball and free orientations; reports/validation/releases.md)."""
MJX_RELEASES = (("4.2.0", "4.2.0"), ("4.1.0", "4.1.0"), ("4.1.0", "4.2.0"))
"""(mujoco-mjx, mujoco) pairs: each MJX release beside its own MuJoCo release, and MJX 4.1.0
beside MuJoCo 4.2.0 (what the extra's earlier bound ``mujoco-mjx<4.2`` installed)."""
WARP_RELEASES = (("4.2.0", "4.2.0"), ("4.0.0", "4.1.0"))
"""(mujoco-warp, mujoco) pairs: the newest beside its MuJoCo, and the release the Warp
engine was written on beside the MuJoCo release it was checked with."""
OUT = "reports/validation/releases"
BASELINE = "reports/validation/results.json"
SCRIPT = "amaps_mj/reports/releases.py"
EXTRA = {"mujoco": ".", "mujoco-mjx": ".[mjx]", "mujoco-warp": ".[warp]"}
"""The project install of each package's session (the port's extra)."""


def _validate(session: nox.Session, package: str, version: str, mujoco: str) -> None:
    """Install the project with the package's extra, then the release (a port beside
    ``mujoco``), and write its record."""
    session.install("-e", EXTRA[package])
    wheels = [f"mujoco=={mujoco}"]
    if package != "mujoco":
        wheels.append(f"{package}=={version}")
    session.install(*wheels)
    session.run("python", SCRIPT, "run", "--package", package, "--version", version,
                "--out", OUT, "--baseline", BASELINE)


@nox.session
@nox.parametrize("mujoco", RELEASES)
def validate_release(session: nox.Session, mujoco: str) -> None:
    _validate(session, "mujoco", mujoco, mujoco)


@nox.session
@nox.parametrize(("mjx", "mujoco"), MJX_RELEASES)
def validate_mjx(session: nox.Session, mjx: str, mujoco: str) -> None:
    _validate(session, "mujoco-mjx", mjx, mujoco)


@nox.session
@nox.parametrize(("warp", "mujoco"), WARP_RELEASES)
def validate_warp(session: nox.Session, warp: str, mujoco: str) -> None:
    _validate(session, "mujoco-warp", warp, mujoco)


@nox.session
@nox.parametrize("package", ("mujoco", "mujoco-mjx", "mujoco-warp"))
def validate_newest(session: nox.Session, package: str) -> None:
    """The newest release of ``package`` in the package index (beside MuJoCo's newest)."""
    def newest(name: str) -> str:
        return session.run("python", SCRIPT, "newest", name, silent=True).strip()

    mujoco = newest("mujoco")
    version = mujoco if package == "mujoco" else newest(package)
    session.log(f"newest: {package} {version} (beside mujoco {mujoco})")
    _validate(session, package, version, mujoco)


@nox.session(venv_backend="none")
def releases_table(session: nox.Session) -> None:
    session.run("python", SCRIPT, "table", OUT, "reports/validation/releases.md")
