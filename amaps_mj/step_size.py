"""The MuJoCo engine's step-size rule: a rate bound, a limit per integrator, a default.

Rate bound. The kinetic energy never grows (dissipation only), and T >= lambda |qdot|^2/2
with lambda the smallest eigenvalue of the joint-space inertia (bus rates and alpha-dot).
That matrix is the locked inertia's x-y block (>= C, the slug adds a positive
semi-definite part) beside the z block [[A + Iz, Iz], [Iz, Iz]], so

    Omega = sqrt(2 T0 / lambda),   lambda = min(C, ((A + 2 Iz) - sqrt(A^2 + 4 Iz^2)) / 2)

bounds sqrt(|w|^2 + alpha-dot^2) for the whole run (free: lambda minus M rho_max^2, the
largest reduction of the inertia about G). Omega is proportional to w0 (T0 ~ C w0^2/2):
1.71 w0 for R = 4.35 ft, beta = 5 (D, E, I, J, K), 3.58 w0 for R = 3.26 ft (A, F, G, H),
8.04 w0 for the small slugs of B and C (the bound is loose there: it lets all the energy
go into the slug).

Limit (refused with :class:`StepSizeError`): Omega dt <= DT_LIMIT_RAD[integrator].

* RK4, 1 rad. Its stability interval on the imaginary axis is |lambda dt| < 2 sqrt 2 =
  2.83 and no mode of the model is faster than Omega: 1 rad keeps a factor 2.8 (6.3 steps
  per revolution at Omega). Measured on case K over 600 s: the energy balance errs by
  4.4e-7 per revolution (2 pi / Omega) at Omega dt = 0.8 and 1.3e-5 at 1.6, fifth order.
* Euler, implicitfast, implicit (first order), 0.01 rad. Measured on case K over 600 s:
  the energy balance errs by 3e-4 per revolution at 0.01 and 1.7e-3 at 0.03, and Euler
  diverges (NaN) at 0.1; implicit stays bounded but is 2 % off at 0.01 to 0.1 (it damps
  the gyroscopic terms). A larger step gives answers wrong in the first digit.

Default: Omega dt = DT_DEFAULT_RAD[integrator] (RK4 0.01 rad: energy balance ~1e-13 over
600 s of case K; first order 1e-3 rad: about 2e-5 per revolution in case K, the price of
a first-order method at an affordable step), then shortened so that an integer number of
steps fits in the sampling interval (the samples fall on the analytic engine's time
grid). Case K with the default sampling: 5.82 ms.

Sweep step (:func:`sweep_omega_dt_rad`, :func:`sweep_dt_s`; RK4)
----------------------------------------------------------------
A sweep needs only the final sense of many runs, and the sense past the separatrix
crossing depends on the last digits anyway (docs/model.md, the ambiguity), so its step is
the largest one that keeps the model's two conserved quantities within stated bounds over
the capped run:

    energy balance max |T + E - T0| / T0 <= SWEEP_ENERGY_BALANCE_MAX = 1e-6
    |h| drift      max ||h| - |h0|| / |h0| <= SWEEP_H_DRIFT_MAX = 1e-6

Reasons: 1e-6 is the bound of the MuJoCo benchmark (benchmarks/results/mujoco.md) and 50
times the analytic engine's balance error at its default tolerance; the separatrix
energy |h|^2 / 2B moves by 2 |h| drift, so the crossing criterion T = |h|^2 / 2B errs by
at most 3e-6 T0. Whether the *statistics* depend on the step is measured, not assumed:
P(+z) at the sweep step against a step 4 times smaller (benchmarks/bench_sweeps.py).

Error model. Both errors scale as (Omega dt)^5 (RK4; fixed time, measured: 1.4x the step
gives 5.5x the error, 1.67x gives 13.5x), and the time scale of every configuration is
1/Omega, so an error coefficient c = error / (Omega dt)^5 over the capped run is a
dimensionless number of the model class. Measured over 5 h (the default cap) for all 11
cases of Table 1 at Omega dt about 0.27 and 0.43 (max over the two): c_h = 9.3e-4 (K),
7.9e-4 (J), 6.3e-4 (I), 5.0e-4 (D), 4.8e-4 (E), 3.2e-4 (H), 1.2e-4 (G), 1.1e-5 (F),
2.2e-6 (A), below 1e-7 (B, C); c_E is 0.45 to 0.65 of c_h in each (K: 6.1e-4). Most of
the error is made in the dissipative transient around the first crossing (case K: 70 %
of it by 30 min), and the rest grows slower than linearly in time. The rule takes the
envelope SWEEP_ERROR_COEFF (c_E 7e-4, c_h 1e-3: above every case) and, for a cap T
longer than SWEEP_CAP_REF_S (5 h), grows it as T / 5 h (conservative: sublinear growth):

    Omega dt = min over (E, h) of (bound / (c * max(1, T / 5 h)))^(1/5),  <= DT_LIMIT_RAD

= 0.251 rad for caps up to 5 h (the |h| bound decides). The step is then dt = Omega dt /
Omega of each configuration (the rate bound above), shortened to an integer divisor of
the sampling interval like the default: case K with the sweep's 8 samples per spin,
6 steps per sample, dt = 0.1309 s (Omega dt 0.223 rad; 3.2e-7 balance, 5.4e-7 |h| drift
measured over 5 h). A shorter cap keeps the step of the 5 h cap (the error of a prefix of
a run is no larger). The first-order integrators cannot meet the bounds at an affordable
step (2e-5 per revolution at 1e-3 rad): their sweep step is their default step.
"""

from __future__ import annotations

import math

from analytic.errors import AmapsError

INTEGRATORS = ("RK4", "Euler", "implicit", "implicitfast")
"""MuJoCo's integrators, by the names of its XML option."""

DT_LIMIT_RAD = {"RK4": 1.0, "Euler": 0.01, "implicit": 0.01, "implicitfast": 0.01}
"""Largest accepted Omega dt, rad (module docstring: stability for RK4, accuracy for the
first-order integrators)."""

DT_DEFAULT_RAD = {"RK4": 0.01, "Euler": 1e-3, "implicit": 1e-3, "implicitfast": 1e-3}
"""Default Omega dt, rad (module docstring)."""


SWEEP_ENERGY_BALANCE_MAX = 1e-6
"""Bound on the energy balance max |T + E - T0| / T0 over a sweep's capped run."""
SWEEP_H_DRIFT_MAX = 1e-6
"""Bound on the |h| drift max ||h| - |h0|| / |h0| over a sweep's capped run."""
SWEEP_CAP_REF_S = 5.0 * 3600.0
"""The run length over which SWEEP_ERROR_COEFF was measured (the default cap), s."""
SWEEP_ERROR_COEFF = {"energy_balance": 7e-4, "h_drift": 1e-3}
"""RK4 error / (Omega dt)^5 over SWEEP_CAP_REF_S: the envelope of Table 1's cases
(module docstring, "Sweep step")."""


MIN_IZ_OVER_A = 1e-12
"""The smallest slug inertia Iz / A the rule takes: A + 2 Iz then differs from A by 1e4
ulp, so lambda keeps 4 digits."""


class StepSizeError(AmapsError):
    """A time step the rule refuses (one-line message)."""


def lambda_min_kg_m2(a_kg_m2: float, c_kg_m2: float, iz_kg_m2: float,
                     free_reduction_kg_m2: float = 0.0) -> float:
    """lambda = min(C, ((A + 2 Iz) - sqrt(A^2 + 4 Iz^2)) / 2) - M rho_max^2, kg m^2
    (module docstring; ``free_reduction_kg_m2`` = M rho_max^2, 0 for the ball joint)."""
    lam = c_kg_m2
    if 0.0 < iz_kg_m2 < MIN_IZ_OVER_A * a_kg_m2:
        raise StepSizeError(
            f"the slug inertia Iz = {iz_kg_m2:.3g} kg m^2 is below {MIN_IZ_OVER_A:g} A: the "
            "step-size rule's lambda = ((A + 2 Iz) - sqrt(A^2 + 4 Iz^2)) / 2 would be lost "
            "in rounding (and the step, ~sqrt(Iz / C) / w0, would need more than 1e9 steps "
            "a run); give a heavier slug for the MuJoCo engine")
    if iz_kg_m2 > 0.0:
        lam = min(lam, 0.5 * ((a_kg_m2 + 2.0 * iz_kg_m2)
                              - math.sqrt(a_kg_m2 * a_kg_m2 + 4.0 * iz_kg_m2 * iz_kg_m2)))
    return lam - free_reduction_kg_m2


def rate_bound_rad_s(kinetic_energy_J: float, lambda_kg_m2: float) -> float:
    """Omega = sqrt(2 T0 / lambda), rad/s: the largest rate the initial energy allows."""
    return math.sqrt(2.0 * kinetic_energy_J / lambda_kg_m2)


def default_dt_s(integrator: str, rate_bound: float, sample_dt_s: float | None = None,
                 omega_dt_rad: float | None = None) -> float:
    """The default step, s: Omega dt = DT_DEFAULT_RAD (or ``omega_dt_rad``), shortened to
    an integer divisor of sample_dt.

    ``omega_dt_rad`` above DT_LIMIT_RAD is refused (:class:`StepSizeError`), as
    :func:`check_dt` refuses such a ``--dt``: shortening it to the sampling interval
    would run a step the user did not ask for while the run records the one asked for."""
    rad = DT_DEFAULT_RAD[integrator] if omega_dt_rad is None else float(omega_dt_rad)
    if not (rad > 0.0 and math.isfinite(rad)):
        raise StepSizeError(f"--omega-dt must be positive, got {omega_dt_rad!r} rad")
    if rad > DT_LIMIT_RAD[integrator] * (1.0 + 1e-12):
        raise StepSizeError(
            f"--omega-dt {rad:g} rad is too large: {integrator} needs Omega dt <= "
            f"{DT_LIMIT_RAD[integrator]:g} rad (the step-size rule); give a smaller "
            "--omega-dt or omit it for the default")
    dt = rad / rate_bound
    if sample_dt_s is not None and sample_dt_s > 0.0:
        dt = sample_dt_s / math.ceil(sample_dt_s / dt * (1.0 - 1e-12))
    return dt


def sweep_omega_dt_rad(integrator: str, cap_s: float) -> float:
    """The sweep step as Omega dt, rad (module docstring, "Sweep step"): the largest that
    keeps the energy balance and the |h| drift of a run of ``cap_s`` under
    SWEEP_ENERGY_BALANCE_MAX and SWEEP_H_DRIFT_MAX; first-order integrators: their
    default."""
    if integrator != "RK4":
        return DT_DEFAULT_RAD[integrator]
    if not (cap_s > 0.0 and math.isfinite(cap_s)):
        raise StepSizeError(f"the time cap must be positive, got {cap_s!r} s")
    growth = max(1.0, cap_s / SWEEP_CAP_REF_S)
    bounds = {"energy_balance": SWEEP_ENERGY_BALANCE_MAX, "h_drift": SWEEP_H_DRIFT_MAX}
    rad = min((bounds[k] / (c * growth)) ** 0.2 for k, c in SWEEP_ERROR_COEFF.items())
    return min(rad, DT_LIMIT_RAD[integrator])


def sweep_dt_s(integrator: str, rate_bound: float, cap_s: float,
               sample_dt_s: float | None = None) -> float:
    """The sweep step, s: :func:`sweep_omega_dt_rad` / Omega, shortened to an integer
    divisor of sample_dt (as :func:`default_dt_s`)."""
    return default_dt_s(integrator, rate_bound, sample_dt_s,
                        sweep_omega_dt_rad(integrator, cap_s))


def dt_limit_s(integrator: str, rate_bound: float) -> float:
    """The largest accepted step, s: DT_LIMIT_RAD / Omega."""
    return DT_LIMIT_RAD[integrator] / rate_bound


def check_dt(dt_s: float, integrator: str, rate_bound: float) -> float:
    """``dt_s`` as a float if the rule accepts it; else :class:`StepSizeError`."""
    dt_s = float(dt_s)
    if not (dt_s > 0.0 and math.isfinite(dt_s)):
        raise StepSizeError(f"--dt must be positive, got {dt_s!r} s")
    limit = dt_limit_s(integrator, rate_bound)
    if dt_s > limit * (1.0 + 1e-12):
        raise StepSizeError(
            f"--dt {dt_s:g} s is too large for this spin: {integrator} needs "
            f"Omega dt <= {DT_LIMIT_RAD[integrator]:g} rad with Omega = "
            f"{rate_bound:.4g} rad/s (the largest rate the initial energy allows), "
            f"i.e. dt <= {limit:.4g} s ("
            + ("RK4 is stable for Omega dt < 2.83; 1 rad keeps a margin of 2.8"
               if integrator == "RK4" else
               "a first-order integrator's energy error reaches 1e-3 per revolution "
               "near 0.03 rad, and Euler diverges at 0.1 rad")
            + "); give a smaller --dt or omit it for the default")
    return dt_s


def rule_text(integrator: str) -> str:
    """The rule in one line (the ``dt_rule`` entry of a run's summary)."""
    return (f"Omega dt <= {DT_LIMIT_RAD[integrator]:g} rad "
            f"(default {DT_DEFAULT_RAD[integrator]:g} rad), Omega = "
            "sqrt(2 T0 / lambda_min) bounds the body and slug rates")
