"""The analytic engine: the discrete-parameter model integrated by a compiled DOP853
(:func:`analytic.integrate.integrate`)."""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType

from amaps_mj.engines.base import (
    AdaptiveIntegrator,
    OnChunk,
    PeerRuns,
    check_model,
    make_options,
    modules_available,
    package_versions,
)
from amaps_mj.engines.base import option as _option
from analytic.config import AmapsConfig
from analytic.run import Run

DEFAULT_RTOL = 1e-14
"""The same value as :data:`analytic.integrate.DEFAULT_RTOL` (a test keeps them equal; not
imported, so that listing engines does not load the integrator)."""
DEFAULT_CHUNK_S = 600.0
"""The same value as :data:`analytic.integrate.DEFAULT_CHUNK_S` (a test keeps them equal)."""


@dataclass(frozen=True)
class AnalyticOptions:
    rtol: float = _option(DEFAULT_RTOL, "--rtol", "relative tolerance of DOP853 (every "
                          "state component; absolute tolerance rtol times its scale)")
    chunk_s: float = _option(DEFAULT_CHUNK_S, None, "seconds of motion per chunk: the "
                             "integrator restarts at each chunk boundary (the sweeps use "
                             "their own chunk length)")


class AnalyticEngine:
    name = "analytic"
    description = ("the paper's discrete-parameter model, DOP853 (CyRK, C++) on a "
                   "numba-compiled right-hand side")
    models = MappingProxyType({
        "full": "rigid slug (Pxy kept in h and T)",
        "paper": "the paper's equations (Pxy neglected in h and T)"})
    options = AnalyticOptions
    validation = None
    """The reference of validate's damped check, not an engine under test."""
    adaptive = AdaptiveIntegrator("rtol")
    """DOP853 with the tolerance ``rtol`` (its only integrator)."""
    peers = PeerRuns(pinned_model="full", tighter=({"rtol": 1e-15},))
    """The pinned ``full`` model only, with the configuration's friction law; DOP853 is
    error-controlled (no fixed step); rtol a decade below the default (1e-14) shows the
    default's own error."""
    install_hint = "pip install 'numba>=0.60' 'CyRK>=0.20,<0.21'"
    spread_options = ({"rtol": 1e-13}, {"rtol": 1e-14}, {"rtol": 1e-15})
    """Option sets whose runs bracket the integration error (amaps_mj/reports/spreads.py):
    the default tolerance and a decade either side."""

    def available(self) -> bool:
        return modules_available("numba", "CyRK")

    def optional_columns(self, model: str) -> tuple[str, ...]:
        return ()

    def versions(self) -> dict[str, str]:
        return package_versions("numpy", "scipy", "numba", "CyRK")

    def run(self, cfg: AmapsConfig, model: str, *, t_end_s: float,
            sample_dt_s: float | None = None, on_chunk: OnChunk | None = None,
            keep: bool = True, **options) -> Run:
        from analytic.integrate import integrate

        check_model(self, model)
        opts = make_options(self, **options)
        return integrate(cfg, model, t_end_s=t_end_s, sample_dt_s=sample_dt_s,
                         rtol=opts.rtol, chunk_s=opts.chunk_s, on_chunk=on_chunk,
                         keep=keep)


ENGINE = AnalyticEngine()
