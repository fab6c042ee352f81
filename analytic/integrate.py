"""Integration of the discrete-parameter model with a compiled DOP853.

The right-hand side of :mod:`analytic.discrete_model` is compiled by numba to a
C callback and integrated by CyRK's C++ DOP853 (Hairer's 8(5,3) pair with
7th-order dense output, as in scipy's DOP853), so no Python runs per step.
Samples come from the dense output at a fixed rate. The run is done in chunks
of ``chunk_s`` seconds of motion (the integrator restarts from the chunk's last
state), so that long runs stream, show progress and can stop early.

Error control: relative tolerance ``rtol`` on every state component, absolute
tolerance ``rtol`` times a physical scale per component: |h| for h, 1 rad for
alpha, Iz w0 for p_alpha, T0 for the dissipated energy, 1 for the quaternion.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from analytic import diagnostics, discrete_model, domain
from analytic.config import AmapsConfig, ConfigError
from analytic.discrete_model import IDX_ALPHA, IDX_E, IDX_H, IDX_Q, N_STATE
from analytic.run import Run
from analytic.streaming import SampleGrid, StreamingSummary

DEFAULT_RTOL = 1e-14
"""Default relative tolerance, fit for reference use (the engine is the reference of the
others): on 600 s of case K the energy lost errs by 1.9e-8 J (9e-11 relative; 1e-12 gave
2.7e-6 J, 1.3e-8 relative, more than the error of MuJoCo's RK4 at its default step) at
about 0.08 ms per simulated second, 1.9 times the cost of 1e-12 (measured in one run,
docs/model.md §12). Its own error is measured by a run at a tenth of it
(:mod:`analytic.reference_error`)."""
DEFAULT_CHUNK_S = 600.0


class IntegrationError(ConfigError):
    """The integrator failed inside the domain (one line: the time interval, the likely
    cause)."""


def default_sample_dt(cfg: AmapsConfig, per_spin_period: int = 20) -> float:
    """A sampling interval of 1/20 of the initial spin period 2 pi / w0, s."""
    return 2.0 * math.pi / cfg.spin_rate_rad_s / per_spin_period


@dataclass
class SampleBlock:
    """Sampled columns of one stretch of a run, SI units (both engines fill the same keys)."""

    columns: dict[str, np.ndarray] = field(default_factory=dict)

    def __len__(self):
        return len(self.columns["t_s"]) if self.columns else 0


def sample_columns(cfg: AmapsConfig, t: np.ndarray, y: np.ndarray,
                   p: np.ndarray) -> dict[str, np.ndarray]:
    """The output columns (:data:`analytic.run.COLUMNS`) for states y (N, 10) at times t
    (N,), SI units."""
    comp = discrete_model.compiled(cfg.friction_law)
    n = t.size
    w = np.empty((n, 3))
    adot = np.empty(n)
    energy = np.empty(n)
    comp.rates_batch_into(w, adot, energy, np.ascontiguousarray(y), p)
    h = y[:, IDX_H]
    return {
        "t_s": t,
        "theta_rad": diagnostics.nutation_angle(h),
        "T_J": energy,
        "e_diss_J": y[:, IDX_E].copy(),
        "alpha_rad": y[:, IDX_ALPHA].copy(),
        "alpha_dot_rad_s": adot,
        "wx_rad_s": w[:, 0].copy(), "wy_rad_s": w[:, 1].copy(), "wz_rad_s": w[:, 2].copy(),
        "hx_kg_m2_s": h[:, 0].copy(), "hy_kg_m2_s": h[:, 1].copy(),
        "hz_kg_m2_s": h[:, 2].copy(),
        "h_mag_kg_m2_s": np.linalg.norm(h, axis=1),
        "reynolds": cfg.reynolds(adot),
        "qw": y[:, 6].copy(), "qx": y[:, 7].copy(), "qy": y[:, 8].copy(),
        "qz": y[:, 9].copy(),
    }


Trajectory = Run
"""The analytic engine's old name of :class:`analytic.run.Run` (kept for callers)."""


def _tolerances(cfg: AmapsConfig, y0: np.ndarray, p: np.ndarray, rtol: float):
    t0 = discrete_model.kinetic_energy(y0, p)
    iz = cfg.slug_Iz_kg_m2
    scale = np.array([cfg.h_mag] * 3 + [1.0, iz * cfg.spin_rate_rad_s, t0, 1.0, 1.0, 1.0, 1.0])
    return np.full(N_STATE, rtol), rtol * scale


def integrate(cfg: AmapsConfig, fidelity: str = "full", t_end_s: float = 1800.0,
              sample_dt_s: float | None = None, rtol: float = DEFAULT_RTOL,
              chunk_s: float = DEFAULT_CHUNK_S, y0: np.ndarray | None = None,
              on_chunk: Callable[[dict[str, np.ndarray]], bool | None] | None = None,
              keep: bool = True) -> Run:
    """Integrate the model from t = 0 to t_end_s (s), sampling every sample_dt_s (s).

    ``on_chunk(columns)`` is called with each new block of samples; returning True
    stops the run there (early stop). KeyboardInterrupt also stops it, keeping the
    samples computed so far (``Run.interrupted``). The columns are
    :data:`analytic.run.COLUMNS`; ``Run.states`` the raw states (N, 10), or (N, 8 + 2 n)
    for a configuration with a list of n ring dampers (:mod:`analytic.multi_ring`).

    ``keep=False`` keeps no trajectory (memory bounded for any run length): the Run holds
    the last block's columns and states only (``Run.kept`` False), and its summary is a
    :class:`analytic.streaming.StreamingSummary` fed exactly the blocks given to
    on_chunk (the same entries as keeping; the Blasius band times to rounding).
    """
    if not isinstance(cfg, AmapsConfig):
        raise ConfigError(f"cfg must be an AmapsConfig, got {type(cfg).__name__}")
    if fidelity not in ("full", "paper"):
        raise ConfigError(f"unknown model fidelity {fidelity!r}; choose one of paper, full")
    # The stated domains (analytic.domain.DOMAINS) of the run's arguments.
    t_end_s = domain.check_run_length(t_end_s, cfg.spin_rate_rad_s, "t_end_s", ConfigError)
    rtol = domain.check("rtol", rtol, "rtol", ConfigError)
    chunk_s = domain.check("chunk_s", chunk_s, "chunk_s", ConfigError)
    dt = default_sample_dt(cfg) if sample_dt_s is None else \
        domain.check("sample_dt_s", sample_dt_s, "sample_dt_s", ConfigError)
    if dt > t_end_s:
        what = "sample_dt_s" if sample_dt_s is not None else \
            "the default sampling interval (1/20 of the spin period)"
        raise ConfigError(f"{what} {dt:g} s is longer than the run (t_end_s {t_end_s:g} s)")
    if on_chunk is not None and not callable(on_chunk):
        raise ConfigError(f"on_chunk must be callable or None, got {on_chunk!r}")
    from analytic._cyrk import solve_segment

    if cfg.original_geometry:
        model, columns_of, tolerances = discrete_model, sample_columns, _tolerances
        idx_q = IDX_Q
    else:  # a damper list (docs/model.md §15)
        from analytic import multi_ring as model

        columns_of, tolerances = model.sample_columns, model.tolerances
        idx_q = slice(4 + 2 * len(cfg.rings), 8 + 2 * len(cfg.rings))
    p = model.params_vector(cfg, fidelity)
    comp = model.compiled(cfg.friction_law)
    y = model.initial_state(cfg, fidelity)
    if y0 is not None:
        try:
            given = np.array(y0, float)
        except (TypeError, ValueError):
            raise ConfigError(f"y0 must be {y.size} numbers, got {y0!r}") from None
        if given.shape != y.shape or not np.isfinite(given).all():
            raise ConfigError(f"y0 must be {y.size} finite numbers (the state of this "
                              f"configuration), got shape {given.shape}")
        y = given
    rtols, atols = tolerances(cfg, y, p, rtol)
    grid = SampleGrid(t_end_s, dt)
    stream = None if keep else StreamingSummary(cfg.energy_final_J)

    def emit(cols) -> bool:
        # The stream counts exactly the blocks handed to on_chunk.
        if stream is not None:
            stream.update(cols)
        return bool(on_chunk(cols)) if on_chunk is not None else False

    blocks_t = [grid.times(0, 1)]
    blocks_y = [y[None, :].copy()]
    emit(columns_of(cfg, blocks_t[0], blocks_y[0], p))
    steps = 0
    interrupted = False
    wall0 = time.perf_counter()
    try:
        # Chunk boundaries on multiples of chunk_s; a chunk without samples joins the next.
        for t_a, t_b, t_eval in grid.chunks(chunk_s):
            try:
                ys, n_steps = solve_segment(comp.address, t_a, t_b, y, t_eval, p, rtols,
                                            atols)
            except RuntimeError as exc:
                raise IntegrationError(f"{exc}; the usual cause is rtol {rtol:g} too "
                                       "tight or too loose for this configuration") from None
            if not np.isfinite(ys).all():
                raise IntegrationError(
                    f"the integration became non-finite between t = {t_a:.6g} and "
                    f"{t_b:.6g} s (rtol {rtol:g}); the configuration is at the edge of its "
                    "domain (docs/domains.md)")
            steps += n_steps
            y = ys[-1].copy()
            # The quaternion is integrated freely; renormalize at chunk boundaries only
            # (the drift within a chunk is at the tolerance level).
            y[idx_q] /= np.linalg.norm(y[idx_q])
            if keep:
                blocks_t.append(t_eval)
                blocks_y.append(ys)
            else:
                blocks_t, blocks_y = [t_eval], [ys]
            if emit(columns_of(cfg, t_eval, ys, p)):
                break
    except KeyboardInterrupt:
        interrupted = True
    t = np.concatenate(blocks_t)
    ys = np.concatenate(blocks_y)
    return Run(engine="analytic", model=fidelity, cfg=cfg,
               columns=columns_of(cfg, t, ys, p), steps=steps,
               wall_s=time.perf_counter() - wall0, interrupted=interrupted,
               options={"rtol": rtol}, states=ys, kept=keep,
               streamed_summary=None if stream is None else stream.result())
