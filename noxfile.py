"""The validation against each MuJoCo release (``pip install -e ".[releases]"``).

    nox -s validate_release            # every release below, one virtualenv each
    nox -s "validate_release(mujoco='4.0.1')"
    nox -s releases_table              # reports/validation/releases.md from the records

Each ``validate_release`` session installs the project and then that mujoco wheel (from
PyPI; pip warns that it is outside pyproject's range when it is, which is the point), and
runs ``amaps-mj validate --quick --json --baseline reports/validation/results.json``
through ``amaps_mj/reports/releases.py`` (a record in out/releases/, kept when the
release does not even import). Virtualenvs are reused (``-R`` is the default here).
"""

from __future__ import annotations

import nox

nox.options.reuse_venv = "yes"
nox.options.sessions = ["validate_release", "releases_table"]

RELEASES = ("4.1.0", "4.0.1", "4.0.0", "3.17.0", "3.3.7")
"""The current release, the one the reports were first written with, the oldest that
passes (4.0.0: bitwise the states of 4.1.0), the last 3.x and an older one, which fail:
their RK4 is second order in the attitude of a ball joint (the 4.0 release brought RK4
for ball and free orientations; reports/validation/releases.md)."""
OUT = "out/releases"
BASELINE = "reports/validation/results.json"


@nox.session
@nox.parametrize("mujoco", RELEASES)
def validate_release(session: nox.Session, mujoco: str) -> None:
    session.install("-e", ".")
    session.install(f"mujoco=={mujoco}")
    session.run("python", "amaps_mj/reports/releases.py", "run", "--mujoco", mujoco,
                "--out", OUT, "--baseline", BASELINE)


@nox.session(venv_backend="none")
def releases_table(session: nox.Session) -> None:
    session.run("python", "amaps_mj/reports/releases.py", "table", OUT,
                "reports/validation/releases.md")
