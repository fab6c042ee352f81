"""One finished run of any engine, and the column contract every engine fills.

The contract is data: :data:`COLUMNS` lists the columns every engine writes for every
model, :data:`OPTIONAL_COLUMNS` the groups of further columns an engine may add (each
engine says which groups it adds for which model). A column is a (name, unit, dtype,
description) tuple; docs/columns.md is the same table for readers (a test keeps the two
equal). The quantities are defined in docs/model.md (state and equations; theta).

:class:`Run` is what an engine's ``run`` returns (in the spirit of scipy's ``OdeResult``):
the effective configuration, the engine and model names, the sampled columns, the step
count, the options the run used, the engine's extra summary entries, the interrupted flag
and the wall time. Options are also attributes (``run.rtol``, ``run.dt_s``).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from analytic import diagnostics
from analytic.config import AmapsConfig
from analytic.errors import AmapsError


class Column(NamedTuple):
    """One sampled column: its name, SI unit ("1" for a pure number), numpy dtype name and
    meaning."""

    name: str
    unit: str
    dtype: str
    description: str


COLUMNS: tuple[Column, ...] = (
    Column("t_s", "s", "float64", "time since the start of the run"),
    Column("theta_rad", "rad", "float64",
           "nutation angle theta = arccos(hz / h_mag) between body z and the angular "
           "momentum"),
    Column("T_J", "J", "float64",
           "kinetic energy T (the rotor's constant axial energy excluded)"),
    Column("e_diss_J", "J", "float64", "energy dissipated by the slug friction so far"),
    Column("alpha_rad", "rad", "float64", "slug trailing-edge angle from body x"),
    Column("alpha_dot_rad_s", "rad/s", "float64", "slug rate relative to the ring"),
    Column("wx_rad_s", "rad/s", "float64", "body rate about body x"),
    Column("wy_rad_s", "rad/s", "float64", "body rate about body y"),
    Column("wz_rad_s", "rad/s", "float64", "body rate about body z (the spin axis)"),
    Column("hx_kg_m2_s", "kg m^2/s", "float64", "angular momentum h, body x component"),
    Column("hy_kg_m2_s", "kg m^2/s", "float64", "angular momentum h, body y component"),
    Column("hz_kg_m2_s", "kg m^2/s", "float64", "angular momentum h, body z component"),
    Column("h_mag_kg_m2_s", "kg m^2/s", "float64",
           "magnitude of h (conserved: its drift is an error)"),
    Column("reynolds", "1", "float64", "slug Reynolds number R D abs(alpha-dot) / nu"),
    Column("qw", "1", "float64", "attitude quaternion (body to inertial), scalar part"),
    Column("qx", "1", "float64", "attitude quaternion, x part"),
    Column("qy", "1", "float64", "attitude quaternion, y part"),
    Column("qz", "1", "float64", "attitude quaternion, z part"),
)
"""The columns every engine writes for every model, in this order."""


class ColumnGroup(NamedTuple):
    """Optional columns an engine may add, all or none of them."""

    name: str
    description: str
    columns: tuple[Column, ...]


OPTIONAL_COLUMNS: tuple[ColumnGroup, ...] = (
    ColumnGroup("mj_diagnostics", "the MuJoCo and MJX engines, every model: MuJoCo's own "
                "momentum and energy beside the formula columns", (
                    Column("mj_hx_kg_m2_s", "kg m^2/s", "float64",
                           "MuJoCo's angular momentum (subtree), body x component"),
                    Column("mj_hy_kg_m2_s", "kg m^2/s", "float64",
                           "MuJoCo's angular momentum (subtree), body y component"),
                    Column("mj_hz_kg_m2_s", "kg m^2/s", "float64",
                           "MuJoCo's angular momentum (subtree), body z component"),
                    Column("mj_T_J", "J", "float64",
                           "MuJoCo's kinetic energy (energy flag), rotor axial energy "
                           "excluded"))),
    ColumnGroup("free_flight", "the MuJoCo and MJX engines, model free: where the mass "
                "centre and the bus go", (
                    Column("com_x_m", "m", "float64", "system mass centre, world x"),
                    Column("com_y_m", "m", "float64", "system mass centre, world y"),
                    Column("com_z_m", "m", "float64", "system mass centre, world z"),
                    Column("bus_x_m", "m", "float64", "bus origin (ring centre), world x"),
                    Column("bus_y_m", "m", "float64", "bus origin (ring centre), world y"),
                    Column("bus_z_m", "m", "float64", "bus origin (ring centre), world z"))),
)
"""Groups of optional columns; an engine declares which groups it adds per model."""

COLUMN_NAMES: tuple[str, ...] = tuple(c.name for c in COLUMNS)


def optional_group(name: str) -> ColumnGroup:
    """The optional column group of this name (KeyError if none)."""
    for g in OPTIONAL_COLUMNS:
        if g.name == name:
            return g
    raise KeyError(name)


def expected_columns(groups: tuple[str, ...] = ()) -> tuple[Column, ...]:
    """The required columns followed by those of the optional ``groups``."""
    return COLUMNS + tuple(c for g in groups for c in optional_group(g).columns)


@dataclass
class Run:
    """A finished run of one engine (what ``Engine.run`` returns), SI units.

    ``columns`` holds the contract's columns (:data:`COLUMNS`, plus the engine's optional
    groups); ``states`` the raw states in the analytic state layout when the engine
    integrates that state (else None: :attr:`y` rebuilds it from the columns).

    A run made with ``keep=False`` (the engines' bounded-memory mode) keeps only its last
    block: ``columns`` (and ``states``) hold the samples of the last chunk streamed to
    ``on_chunk``, ``kept`` is False, and ``streamed_summary`` holds the summary of every
    sample streamed (:class:`analytic.streaming.StreamingSummary`), which
    :meth:`summary` returns.
    """

    engine: str
    model: str
    cfg: AmapsConfig
    """The effective configuration (MuJoCo: A, B, C of the compiled bus)."""
    columns: dict[str, np.ndarray]
    steps: int
    wall_s: float
    interrupted: bool = False
    options: dict = field(default_factory=dict)
    """The engine options the run used (analytic: rtol; MuJoCo: integrator, dt_s, inertia)."""
    extra_summary: dict = field(default_factory=dict)
    """Engine-specific summary entries (added to ``simulate --json``)."""
    states: np.ndarray | None = None
    streamed_summary: dict | None = None
    """The summary computed as the run streamed (runs made with keep=False), else None."""
    kept: bool = True
    """False when ``columns`` hold only the last streamed block (keep=False)."""

    def __getattr__(self, name: str):
        # Options read as attributes (run.rtol, run.dt_s), as scipy's OdeResult keys.
        if name.startswith("__") or name == "options":
            raise AttributeError(name)
        opts = self.__dict__.get("options", {})
        if name in opts:
            return opts[name]
        raise AttributeError(f"{type(self).__name__!r} of the {self.__dict__.get('engine')} "
                             f"engine has no attribute or option {name!r}")

    @property
    def fidelity(self) -> str:
        """The model name (the analytic engine's word for it)."""
        return self.model

    @property
    def t(self) -> np.ndarray:
        return self.columns["t_s"]

    def h_body(self) -> np.ndarray:
        """Angular momentum in body axes, (N, 3), kg m^2/s."""
        c = self.columns
        return np.column_stack([c["hx_kg_m2_s"], c["hy_kg_m2_s"], c["hz_kg_m2_s"]])

    @property
    def y(self) -> np.ndarray:
        """The samples in the analytic state layout (h, alpha, p_alpha, e_diss, q), (N, 10);
        p_alpha = Iz (wz + alpha-dot) when the engine does not keep that state."""
        if self.states is not None:
            return self.states
        if not self.cfg.original_geometry:
            raise AmapsError("a run of a damper list without its states has no state in the "
                             "one-ring layout; the analytic engine keeps them (Run.states)")
        c = self.columns
        iz = self.cfg.slug_Iz_kg_m2
        return np.column_stack([self.h_body(), c["alpha_rad"],
                                iz * (c["wz_rad_s"] + c["alpha_dot_rad_s"]), c["e_diss_J"],
                                c["qw"], c["qx"], c["qy"], c["qz"]])

    def to_dataframe(self):
        """The columns as a pandas DataFrame (one row per sample, the columns in contract
        order; names carry the SI unit, :data:`COLUMNS` says what each is).

        pandas is an optional dependency (``pip install 'amaps-mj[pandas]'``); without it
        this raises one :class:`analytic.errors.AmapsError` line saying so. The arrays
        themselves are :attr:`columns` (numpy, no pandas needed).
        """
        try:
            import pandas as pd
        except ImportError:
            raise AmapsError("Run.to_dataframe needs pandas: pip install 'amaps-mj[pandas]' "
                             "(or use run.columns, a dict of numpy arrays)") from None
        return pd.DataFrame(self.columns)

    def summary(self) -> dict:
        """:func:`analytic.diagnostics.summarize` of the columns (or, for a run made with
        keep=False, ``streamed_summary``: the same entries over every streamed sample).

        T_final is the configuration's |h|^2 / (2 (A + Iz)); for MuJoCo's ``free`` model the
        final spin is about the system mass centre, whose inertia is smaller by M |rho|^2
        (7 kg m^2 of 10168 in case K), which the energy_lost_fraction ignores.
        """
        if self.streamed_summary is not None:
            return copy.deepcopy(self.streamed_summary)
        c = self.columns
        return diagnostics.summarize(c["t_s"], self.h_body(), c["T_J"], c["e_diss_J"],
                                     c["alpha_dot_rad_s"], c["reynolds"],
                                     self.cfg.energy_final_J)
