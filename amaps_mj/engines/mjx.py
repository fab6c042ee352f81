"""The MJX engine: the MuJoCo engine's model (:class:`amaps_mj.physics.AmapsPhysics`),
stepped by MJX (MuJoCo in JAX) in float64, on the CPU or on JAX's default device.

Same models (``full``: ball joint, ``free``: free joint, ``rigid``: no slug), inertias
(paper, geometry), step rule (:mod:`amaps_mj.step_size`, same default) and columns as the C engine
(:mod:`amaps_mj.engines.mujoco_c`): the MJX states become the C engine's state rows
(time, qpos, qvel, act) and :meth:`AmapsPhysics.columns` computes the columns from them
(its ``mj_*`` diagnostics are then the C library's, evaluated on MJX's states).

Precision: ``jax_enable_x64`` is switched on before the first array is made (for the
whole process: JAX has one setting). Integrators: RK4 and Euler. ``mjx.put_model``
refuses the ``implicit`` integrator and the energy flag (mujoco-mjx 4.1.0 and 4.2.0);
the flag is cleared on a copy of the model (it only makes MuJoCo fill ``data.energy``;
the energies are computed from the state by the project's formulas); ``implicitfast`` is
not offered
(on this model it equals Euler, :mod:`amaps_mj.step_size`).

The slug friction, stage by stage
---------------------------------
MJX has no passive-force callback. The C engine's callback (:mod:`amaps_mj.damping`)
evaluates Q = -K sign(a')|a'|^(7/4) (N m) and P = K|a'|^(11/4) (W) at every stage of
the integrator, adds Q to the slug dof's force and writes P into the ``ctrl`` of the
energy actuator, whose activation E obeys dE/dt = ctrl (the dissipated energy, J,
integrated by the integrator itself). Here :func:`_stage_forward` does the same before
each ``mjx.forward``: Q into ``qfrc_applied[slug dof]`` (``qfrc_passive`` is recomputed
by ``mjx.forward``; both enter qfrc_smooth as a plain sum, and the other applied and
passive forces are zero), P into ``ctrl[energy]``. The step is then MuJoCo's own:

* Euler: ``_stage_forward``, then the public ``mjx.euler``.
* RK4: :func:`_rk4`, MuJoCo's ``mj_RungeKutta`` (classic RK4 tableau; positions of ball
  and free joints advanced on the quaternion with the Runge-Kutta-Munthe-Kaas correction
  of the stage velocities) written as ``mjx.rungekutta4`` is, with ``_stage_forward``
  for each of its four forward evaluations. Holding Q fixed over the step instead (in
  ``qfrc_applied``, with ``mjx.step``) would be first order in the energy lost.

Private MJX functions used (all here, in :func:`_mjx_private`): ``_integrate_pos`` and
``_rk_correct_vel`` of ``mujoco.mjx._src.forward`` (the quaternion integration and the
RKMK correction; MJX has no public form of them). Checked with 4.1.0 and 4.2.0 (in 4.2.0
both take (joint types, positions or velocities, velocity increment, dt) as called here).
pyproject pins the mujoco-mjx range they were checked for; tests/test_mjx_engine.py
checks that undamped MJX equals the C engine, which fails if they change.

The friction laws in JAX: :func:`blasius_law_jax` is the arithmetic of the C callback's
kernel :func:`analytic.slug.blasius_law_roots` (square roots only, correctly rounded, so
the two agree bitwise: tested) in jax.numpy, which ``analytic`` may not import;
:func:`laminar_turbulent_law_jax` is :func:`analytic.slug.laminar_turbulent_law` (the
same branch-free operations; its powers are XLA's, so agreement is to a few ulp). A
configuration with a law not in :data:`_JAX_LAWS` is refused.

Run loop
--------
One jitted function advances the state by a block of BLOCK_SAMPLES samples (each a
``fori_loop`` of up to round(sample_dt / dt) steps; a block past the end of the run is
padded with zero-step samples, dropped) and returns the state rows. It is compiled once
per process, integrator and model structure (about 10 s on a CPU; the step size, K and
the state are arguments, so other steps and cases reuse it); the first call of a run
does no step and is timed as ``compile_s``. Every ``chunk_s`` of motion the rows become
columns and go to ``on_chunk`` (True stops; Ctrl-C keeps the samples so far), as in the
C engine. A non-finite value stops the run with one :class:`MjxEngineError`.

Batches: :meth:`MjxEngine.run_batch` steps several initial states of one model together
(``jax.vmap``, :mod:`amaps_mj.engines.mjx_batch`), each run stopping at its own
``on_chunk``; the ambiguity sweeps use it.
"""

from __future__ import annotations

import contextlib
import copy
import functools
import io
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from amaps_mj.engines.base import (
    EngineError,
    ValidationPlan,
    check_model,
    make_options,
    modules_available,
    package_versions,
)
from amaps_mj.engines.base import option as _option
from amaps_mj.engines.mujoco_c import (
    MODEL_JOINTS,
    MODEL_SLUG,
    MujocoEngine,
    MujocoOptions,
    SampleBlocks,
    check_finite_rows,
    check_friction,
    mujoco_side_summary,
    physics_entries,
)
from amaps_mj.mujoco_side_stream import MujocoSideStream
from analytic.config import AmapsConfig
from analytic.run import Run
from analytic.streaming import StreamingSummary

INTEGRATORS = ("RK4", "Euler")
"""The MuJoCo integrators this engine offers (module docstring)."""

DEFAULT_CHUNK_S = 120.0
"""Seconds of motion per chunk (one on_chunk call), as in the C engine."""

BLOCK_SAMPLES = 64
"""Samples per call of the compiled function (a fixed shape: one compile per model)."""

PRECISION = "float64"


class MjxEngineError(EngineError):
    """An MJX run that cannot be done as asked, or that went wrong (one line)."""


@dataclass(frozen=True)
class MjxOptions(MujocoOptions):
    """The C engine's options (step, inertia), with the integrators MJX has."""

    integrator: str = _option("RK4", "--integrator", "MuJoCo integrator: RK4 or Euler "
                              "(mjx.put_model refuses implicit)")


class MjxEngine(MujocoEngine):
    """The C engine's model, models and options, stepped by MJX (:func:`simulate`)."""

    name = "mjx"
    description = ("the MuJoCo engine's model stepped by MJX (MuJoCo in JAX), float64, "
                   "the slug friction at every integrator stage")
    options = MjxOptions
    integrators = INTEGRATORS
    validation = ValidationPlan(
        integrators=(("RK4", 4), ("Euler", 1)), short_grid=True,
        note="RK4 and Euler only (mjx.put_model refuses implicit; implicitfast is Euler on "
             "this model); the quick step grid in every mode (MJX is slower per step on a "
             "CPU and compiles per model)")
    install_hint = "pip install 'amaps-mj[mjx]' (mujoco-mjx and jax)"

    def available(self) -> bool:
        return modules_available("jax", "mujoco") and bool(package_versions("mujoco-mjx"))

    def versions(self) -> dict[str, str]:
        return package_versions("mujoco-mjx", "mujoco", "jax", "jaxlib", "numpy")

    def simulate_fn(self):
        return simulate

    def run_batch(self, cfgs, model: str, *, t_end_s: float,
                  sample_dt_s: float | None = None, on_chunk=None, on_end=None,
                  width: int | None = None, **options):
        """Runs of one model from several initial states, stepped together
        (:func:`amaps_mj.engines.mjx_batch.run_batch`; the batch path of
        :mod:`amaps_mj.engines.base`)."""
        from amaps_mj.engines import mjx_batch

        check_model(self, model)
        o = make_options(self, **options)
        check_friction(self, o, batch=True)
        return mjx_batch.run_batch(cfgs, model, o.integrator, o.dt_s, o.inertia,
                                   t_end_s=t_end_s, sample_dt_s=sample_dt_s,
                                   on_chunk=on_chunk, on_end=on_end, width=width,
                                   omega_dt_rad=o.omega_dt_rad)


ENGINE = MjxEngine()


# ------------------------------------------------------------------------ JAX, MJX
@functools.cache
def _jax():
    """(jax, jax.numpy, mujoco.mjx) with float64 on (before any array is made).

    mujoco.mjx prints to stdout when MuJoCo Warp is missing; that is kept out of the
    command's output (``simulate --json`` writes JSON there).
    """
    import jax

    jax.config.update("jax_enable_x64", True)
    import jax.numpy as jnp

    with contextlib.redirect_stdout(io.StringIO()):
        from mujoco import mjx
    return jax, jnp, mjx


@functools.cache
def _mjx_private():
    """The private MJX functions this engine needs (module docstring), in one place."""
    _jax()
    from mujoco.mjx._src import forward as f

    return f._integrate_pos, f._rk_correct_vel


def blasius_law_jax(alpha_dot_rad_s, k, crossover_rate_rad_s=0.0):
    """(Q, P) of the Blasius law, Q = -K sign(a')|a'|^(7/4) (N m), P = K|a'|^(11/4) (W),
    in jax.numpy with the arithmetic of :func:`analytic.slug.blasius_law_roots`:
    |a'|^(3/4) = sqrt(|a'|) sqrt(sqrt(|a'|)), q = K (|a'| |a'|^(3/4)), P = q |a'|
    (``crossover_rate_rad_s`` ignored, as in the analytic kernel)."""
    _, jnp, _ = _jax()
    a = jnp.abs(alpha_dot_rad_s)
    r = jnp.sqrt(a)
    q = k * (a * (r * jnp.sqrt(r)))
    return jnp.where(alpha_dot_rad_s < 0.0, q, -q), q * a


def laminar_turbulent_law_jax(alpha_dot_rad_s, k, crossover_rate_rad_s):
    """(Q N m, P W) of :func:`analytic.slug.laminar_turbulent_law` in jax.numpy, the same
    operations: m = max(|a'|, a_c), r = |a'| / m, Q = -K sign(a') m^(7/4) r,
    P = (K m^(11/4)) r^2 (Hagen-Poiseuille below a_c, Blasius above; docs/model.md §3.1)."""
    _, jnp, _ = _jax()
    mag = jnp.abs(alpha_dot_rad_s)
    m = jnp.maximum(mag, crossover_rate_rad_s)
    r = mag / m
    return -k * jnp.copysign(m**1.75 * r, alpha_dot_rad_s), (k * m**2.75) * (r * r)


_JAX_LAWS = {"blasius": blasius_law_jax, "laminar-turbulent": laminar_turbulent_law_jax}
"""Friction-law name (:data:`analytic.slug.FRICTION_LAWS`) -> its JAX kernel."""

# Classic RK4 (MuJoCo's mj_RungeKutta and mjx.rungekutta4): stage nodes c, diagonal of
# the (diagonal) matrix a, weights b.
_RK4_C = (0.5, 0.5, 1.0)
_RK4_B = (1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0)


def _stage_forward(m, d, k, dof: int, ctrl: int, law):
    """``mjx.forward`` with the slug friction of the stage's state: Q into
    qfrc_applied[dof], P into ctrl[ctrl] (module docstring); ``k`` = (K, a_c)."""
    _, _, mjx = _jax()
    q, p = law(d.qvel[dof], k[0], k[1])
    d = d.replace(qfrc_applied=d.qfrc_applied.at[dof].set(q), ctrl=d.ctrl.at[ctrl].set(p))
    return mjx.forward(m, d)


def _rk4(m, d0, stage):
    """One RK4 step from ``d0``, already forwarded (``stage``) at its state: MuJoCo's
    mj_RungeKutta as ``mjx.rungekutta4`` writes it, ``stage`` for every forward."""
    integrate_pos, correct_vel = _mjx_private()
    dt = m.opt.timestep
    jt = m.jnt_type
    b0 = _RK4_B[0]
    qvel, qacc, act_dot = b0 * d0.qvel, b0 * d0.qacc, b0 * d0.act_dot
    kqvel, d = d0.qvel, d0
    for a, b, c in zip(_RK4_C, _RK4_B[1:], _RK4_C, strict=True):
        dqvel, dqacc, dact = a * kqvel, a * d.qacc, a * d.act_dot
        d = d.replace(qpos=integrate_pos(jt, d0.qpos, dqvel, dt),
                      qvel=d0.qvel + dqacc * dt, act=d0.act + dact * dt,
                      time=d0.time + c * dt)
        kqvel = d.qvel
        d = stage(m, d)
        kqvel = correct_vel(jt, kqvel, dqvel, dt)  # RKMK: rotation-vector rates
        qvel = qvel + b * kqvel
        qacc = qacc + b * d.qacc
        act_dot = act_dot + b * d.act_dot
    return d.replace(qpos=integrate_pos(jt, d0.qpos, qvel, dt), qvel=d0.qvel + qacc * dt,
                     act=d0.act + act_dot * dt, time=d0.time + dt)


def step_fn(integrator: str, dof: int, ctrl: int, law_name: str) -> Callable:
    """One step (m, d, k) -> d, ``k`` = (K, a_c): the friction of the step's start, then
    RK4 (:func:`_rk4`, the friction at every stage) or ``mjx.euler``; traced by the jitted
    blocks (here and in :mod:`amaps_mj.engines.mjx_batch`); ``dof`` -1: a model without
    the slug (no friction stage)."""
    _, _, mjx = _jax()
    law = _JAX_LAWS[law_name]

    def step(m, d, k):
        if dof < 0:  # no slug (the rigid model): MuJoCo's forward, no friction
            stage = lambda m, d: mjx.forward(m, d)  # noqa: E731
        else:
            stage = functools.partial(_stage_forward, k=k, dof=dof, ctrl=ctrl, law=law)
        d = stage(m, d)
        return _rk4(m, d, stage) if integrator == "RK4" else mjx.euler(m, d)

    return step


@functools.cache
def _block_fn(integrator: str, dof: int, ctrl: int, law_name: str):
    """The jitted block (module docstring): (m, d, (K, a_c), counts) -> (d, rows)."""
    jax, _, _ = _jax()
    step = step_fn(integrator, dof, ctrl, law_name)

    def block(m, d, k, counts):
        def sample(d, n):
            d = jax.lax.fori_loop(0, n, lambda _, dd: step(m, dd, k), d)
            return d, state_row(d)

        return jax.lax.scan(sample, d, counts)

    return jax.jit(block)


def state_row(d):
    """The C engine's state row (time, qpos, qvel, act) of an mjx.Data."""
    _, jnp, _ = _jax()
    return jnp.concatenate([d.time[None], d.qpos, d.qvel, d.act])


# -------------------------------------------------------------------------- simulate
@dataclass
class MjxModel:
    """The C engine's physics and its MJX twin, ready to step."""

    physics: object
    """The :class:`amaps_mj.physics.AmapsPhysics` (the C model: columns, step rule)."""
    mx: object
    """The mjx.Model (energy flag cleared)."""
    dx: object
    """The mjx.Data at the initial state."""
    block: Callable
    k: float
    """The friction coefficient, 0 for an undamped run."""
    crossover_rate: float = 0.0
    """The friction law's crossover slug rate a_c, rad/s (0 for Blasius)."""


def prepare(cfg: AmapsConfig, model: str = "full", integrator: str = "RK4",
            dt_s: float | None = None, inertia: str = "paper",
            sample_dt_s: float | None = None, omega_dt_rad: float | None = None,
            damped: bool = True) -> MjxModel:
    """The C engine's :class:`AmapsPhysics` and its MJX model and data at the initial
    state. ``damped=False``: no slug friction (K = 0), for comparisons."""
    import mujoco

    from amaps_mj import damping
    from amaps_mj.physics import AmapsPhysics

    if model not in MODEL_JOINTS:
        raise MjxEngineError(f"unknown MJX model {model!r}; choose one of "
                             f"{', '.join(MODEL_JOINTS)}")
    if integrator == "implicit":
        raise MjxEngineError("--integrator implicit is not available in MJX (mjx.put_model "
                             "refuses it); choose RK4 or Euler, or --engine mujoco")
    if integrator not in INTEGRATORS:
        raise MjxEngineError(f"--integrator {integrator} is not offered by the mjx engine; "
                             f"choose one of {', '.join(INTEGRATORS)}")
    if cfg.friction_law not in _JAX_LAWS:
        raise MjxEngineError(f"the mjx engine has no JAX form of the friction law "
                             f"{cfg.friction_law!r}; use --engine mujoco")
    if dt_s is not None and omega_dt_rad is not None:
        raise MjxEngineError("give the step as --dt or as --omega-dt, not both")
    if not cfg.original_geometry:
        raise MjxEngineError("the mjx engine runs the paper's one ring only (no damper "
                             "list, docs/model.md §15); use --engine mujoco")
    physics = AmapsPhysics(cfg, joint=MODEL_JOINTS[model], inertia=inertia,
                           slug=MODEL_SLUG[model], integrator=integrator, dt_s=dt_s,
                           sample_dt_s=sample_dt_s, omega_dt_rad=omega_dt_rad)
    if physics.has_rotor:
        raise MjxEngineError("the mjx engine does not run the gyrostat rotor; use "
                             "--engine mujoco")
    _, _, mjx = _jax()
    m = physics.model
    m2 = copy.deepcopy(m)
    m2.opt.enableflags &= ~int(mujoco.mjtEnableBit.mjENBL_ENERGY)
    mx = mjx.put_model(m2)
    dx = mjx.put_data(m2, physics.data)
    lay = physics.layout
    if physics.has_slug:
        ctrl = int(m.actuator(damping.ENERGY_ACTUATOR).id)
        block = _block_fn(integrator, int(lay.alpha_dot), ctrl, cfg.friction_law)
    else:
        block = _block_fn(integrator, -1, -1, cfg.friction_law)
    k = float(physics.cfg.friction_coefficient) if damped else 0.0
    return MjxModel(physics=physics, mx=mx, dx=dx, block=block, k=k,
                    crossover_rate=float(physics.cfg.friction_crossover_rate_rad_s))


def run_loop(p: MjxModel, t_end_s: float, sample_every: int,
             chunk_s: float = DEFAULT_CHUNK_S,
             on_chunk: Callable[[dict], bool | None] | None = None,
             keep: bool = True, streams: tuple = (),
             sample_dt_s: float | None = None) -> dict:
    """Step ``p`` from its initial state (time 0) for t_end_s, sampling every
    ``sample_every`` steps (module docstring), the last sample at t_end_s after one
    shorter step, the times those of the grid of ``sample_dt_s`` when the step divides it
    (:mod:`amaps_mj.engines.step_schedule`, as the C engine). Returns columns, states
    (the C engine's state rows), steps, wall_s, compile_s, interrupted.

    As the C engine's run loop: each of ``streams`` (the streaming summaries) is fed every
    block just before on_chunk gets it; ``keep=False`` keeps only the last block."""
    from amaps_mj.engines.step_schedule import StepSchedule

    jax, jnp, _ = _jax()
    physics = p.physics
    dt = physics.dt
    k_every = max(1, int(sample_every))
    sched = StepSchedule(t_end_s, dt, k_every, sample_dt_s)
    per_chunk = max(1, round(chunk_s / (k_every * dt)))
    # Steps per sample for the whole run: k_every, the last the whole steps left; then
    # the short step to t_end (the model with that step: an argument, no new compile).
    n_samples = sched.n
    counts = sched.counts()
    short = sched.last_step_s
    mx_short = (p.mx.replace(opt=p.mx.opt.replace(
        timestep=jnp.asarray(short, dtype=jnp.asarray(p.mx.opt.timestep).dtype)))
        if short else None)
    one = np.zeros(BLOCK_SAMPLES, dtype=np.int64)
    one[0] = 1

    kk = jnp.asarray([p.k, p.crossover_rate], dtype=jnp.float64)
    wall0 = time.perf_counter()
    d, _ = p.block(p.mx, p.dx, kk, jnp.zeros(BLOCK_SAMPLES, dtype=jnp.int64))
    jax.block_until_ready(d)
    compile_s = time.perf_counter() - wall0

    first = physics.state_vector()[None]
    blocks = SampleBlocks(keep, streams, on_chunk)
    blocks.add_first(first, physics.columns(np.zeros(1), first))
    d = p.dx
    done = 0  # samples taken
    interrupted = stop = False
    wall0 = time.perf_counter()
    while done < n_samples and not stop:
        rows_chunk = []
        i0 = done
        try:
            while done < n_samples and done - i0 < per_chunk:
                # The last sample, when it ends with the short step, in a block of its own.
                last = n_samples - 1 if short else n_samples
                n = min(BLOCK_SAMPLES, (last - done) or 1, per_chunk - (done - i0))
                c = np.zeros(BLOCK_SAMPLES, dtype=np.int64)
                c[:n] = counts[done:done + n]
                d, rows = p.block(p.mx, d, kk, jnp.asarray(c))
                if short and done + n == n_samples:
                    d, rows = p.block(mx_short, d, kk, jnp.asarray(one))
                rows = np.asarray(rows)[:n]
                rows_chunk.append(rows)
                done += n
                if not np.isfinite(rows).all():
                    break
        except KeyboardInterrupt:
            interrupted = True
        if rows_chunk:
            rows = np.concatenate(rows_chunk)
            t = sched.times(i0 + 1, i0 + 1 + len(rows))
            _check_finite(physics, t, rows, float(sched.times(i0, i0 + 1)[0]))
            stop = blocks.add(rows, physics.columns(t, rows))
        if interrupted or blocks.interrupted:
            break
    wall = time.perf_counter() - wall0
    return {"columns": blocks.columns(), "states": blocks.state_rows(),
            "steps": sched.steps_before(done) if done else 0, "wall_s": wall,
            "compile_s": compile_s, "interrupted": interrupted or blocks.interrupted}


def _check_finite(physics, t: np.ndarray, rows: np.ndarray, t_prev: float) -> None:
    """One :class:`MjxEngineError` naming the sample interval of the first non-finite row
    (:func:`amaps_mj.engines.mujoco_c.check_finite_rows`)."""
    check_finite_rows(physics, t, rows, t_prev, MjxEngineError, "MJX")


def simulate(cfg: AmapsConfig, model: str = "full", integrator: str = "RK4",
             dt_s: float | None = None, inertia: str = "paper", t_end_s: float = 1800.0,
             sample_dt_s: float | None = None,
             on_chunk: Callable[[dict], bool | None] | None = None,
             chunk_s: float = DEFAULT_CHUNK_S, omega_dt_rad: float | None = None,
             damped: bool = True, keep: bool = True) -> Run:
    """Run the MJX model ``full`` (ball) or ``free`` from the analytic initial state,
    sampled as the C engine's :func:`amaps_mj.engines.mujoco_c.simulate` samples."""
    from analytic.integrate import default_sample_dt

    if not (t_end_s > 0.0 and math.isfinite(t_end_s)):
        raise MjxEngineError(f"run length must be positive, got {t_end_s!r} s")
    sample_dt = default_sample_dt(cfg) if sample_dt_s is None else float(sample_dt_s)
    if not sample_dt > 0.0:
        raise MjxEngineError(f"sample interval must be positive, got {sample_dt!r} s")
    p = prepare(cfg, model, integrator, dt_s, inertia, sample_dt, omega_dt_rad, damped)
    physics = p.physics
    every = max(1, round(sample_dt / physics.dt))
    streams = () if keep else (StreamingSummary(physics.cfg.energy_final_J),
                               MujocoSideStream(physics_entries(physics)))
    raw = run_loop(p, t_end_s, every, chunk_s=chunk_s, on_chunk=on_chunk, keep=keep,
                   streams=streams, sample_dt_s=sample_dt)
    jax, _, _ = _jax()
    extra = mujoco_side_summary(physics, raw["columns"]) if keep else streams[1].result()
    extra.update({"dt": physics.dt,
                  "sample_dt_effective_s": every * physics.dt,
                  "precision": PRECISION,
                  "device": jax.default_backend(),
                  "damped": bool(damped),
                  "compile_s": raw["compile_s"],
                  "steps_per_wall_s": (raw["steps"] / raw["wall_s"] if raw["wall_s"] > 0
                                       else None),
                  "friction": "evaluated at every integrator stage (Q in qfrc_applied, P "
                              "into the energy actuator's ctrl)"})
    return Run(engine=ENGINE.name, model=model, cfg=physics.cfg, columns=raw["columns"],
               steps=raw["steps"], wall_s=raw["wall_s"], interrupted=raw["interrupted"],
               options={"integrator": integrator, "dt_s": physics.dt, "inertia": inertia,
                        **physics.step_options(omega_dt_rad)},
               extra_summary=extra, kept=keep,
               streamed_summary=None if keep else streams[0].result())
