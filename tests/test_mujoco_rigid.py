"""The rigid bus in MuJoCo against the exact torque-free solution (docs/model.md §12.1).

The builder's bus without the slug (``slug=False``: no hinge, no damping) on a ball joint
(and once on a free joint), stepped by MuJoCo, against :mod:`analytic.rigid_exact`
(Jacobi elliptic functions, attitude by the elliptic integral of the third kind), on the
AMAPS inertia and two other A > B > C sets, each on both sides of the separatrix:

* theta0 = 89 deg (the AMAPS initial state, body y near H): the polhode circles the minor
  axis ("minor" family);
* theta0 = 10 deg: it circles the major axis ("major" family).

Spin rate 1 rad/s (case K's w0), so Omega (the engine's rate bound) is about 1 rad/s and
dt in s is Omega dt in rad. Measures, each the maximum over samples 1/20 of a nutation
period apart: angular velocity error |w - w_exact| / |w(0)|, attitude error (the angle of
the rotation between MuJoCo's and the exact quaternion, rad), drift of |h| and of T
(relative). The reference is exact to ~1e-13 (its docstring): far below every error here.

Orders of convergence from step halving, p = log2(e(dt) / e(dt/2)):

* RK4 over 50 nutation periods (450 to 1350 s), dt = 0.1, 0.05, 0.025 s.
* Euler and implicit are first order, and their error after 50 periods is large at
  affordable steps (Euler's |h| grows by about Omega dt per radian of nutation): over 50
  periods on the AMAPS initial state (minor family, 9 s period) with dt = 1, 0.5, 0.25 ms
  (at 4, 2, 1 ms the errors reach 1.7e-2 rad of attitude and the dt^2 terms show: apparent
  orders 0.72 to 1.35), and over 3 periods on the other five cases with dt = 2, 1, 0.5 ms
  (50 periods there at asymptotic steps would take 1.5e7 more steps, beyond the suite's
  time budget).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from amaps_mj import physics
from amaps_mj.engines.mujoco_c import run_loop
from analytic import rigid_exact as rx
from analytic.config import case_config

BASE = case_config("K")
INERTIA_SETS = {
    # name: (A, B, C) kg m^2 on z, x, y; all satisfy A > B > C and A <= B + C.
    "amaps": (BASE.A_kg_m2, BASE.B_kg_m2, BASE.C_kg_m2),
    "near_planar": (3.0, 2.0, 1.5),
    "spread": (10.0, 7.0, 4.0),
}
FAMILIES = {89.0: "minor", 10.0: "major"}
CASES = [(name, th) for name in INERTIA_SETS for th in FAMILIES]

RK4_STEPS = (0.1, 0.05, 0.025)
EULER_STEPS_LONG = (1e-3, 5e-4, 2.5e-4)
EULER_STEPS_SHORT = (2e-3, 1e-3, 5e-4)

# Apparent orders asserted (the reasons):
# RK4: the global error is C4 dt^4 + C5 dt^5 + ...; the conserved quantities drift at
# fifth order (RK4 keeps a quadratic invariant of a rotation to (Omega dt)^6/72 per step,
# summed over t/dt steps), and that drift shifts the nutation phase, so the w and attitude
# errors mix dt^4 and dt^5 terms: their apparent order lies between 4 and 5. Margin 0.5
# below 4 for the scatter of a maximum over samples, none needed above 5.
RK4_ORDER_STATE = (3.5, 5.0)
# |h| and T drift: fifth order (above), +-0.5.
RK4_ORDER_INVARIANTS = (4.5, 5.5)
# Euler / implicit: first order; the next term (dt^2) can only raise the apparent order
# while it matters; 0.1 below, 0.3 above.
FIRST_ORDER = (0.9, 1.3)


def rigid_run(name, theta0_deg, integrator, dt, n_periods, joint="ball"):
    """(errors dict, RigidSolution) of one MuJoCo run against the exact solution."""
    a, b, c = INERTIA_SETS[name]
    cfg = BASE.replace(A_kg_m2=a, B_kg_m2=b, C_kg_m2=c, theta0_rad=math.radians(theta0_deg),
                       spin_rate_rad_s=1.0)
    ph = physics.AmapsPhysics(cfg, joint=joint, slug=False, integrator=integrator, dt_s=dt)
    sol = rx.RigidSolution([ph.cfg.B_kg_m2, ph.cfg.C_kg_m2, ph.cfg.A_kg_m2], ph.bus_omega,
                           ph.bus_quat)
    every = max(1, round(sol.period / 20.0 / dt))
    run = run_loop(ph, n_periods * sol.period, every, diagnostics_columns=False)
    col = run.columns
    t = col["t_s"]
    w = np.column_stack([col["wx_rad_s"], col["wy_rad_s"], col["wz_rad_s"]])
    q = np.column_stack([col["qw"], col["qx"], col["qy"], col["qz"]])
    hmag, energy = col["h_mag_kg_m2_s"], col["T_J"]
    err = {
        "w": float(np.max(np.linalg.norm(w - sol.omega(t), axis=1)) / np.linalg.norm(w[0])),
        "attitude": float(np.max(rx.rotation_angle(q, sol.quat(t)))),
        "h_drift": float(np.max(np.abs(hmag / hmag[0] - 1.0))),
        "T_drift": float(np.max(np.abs(energy / energy[0] - 1.0))),
        "T_signed_end": float(energy[-1] / energy[0] - 1.0),
        "h_signed_end": float(hmag[-1] / hmag[0] - 1.0),
        "t_end": float(t[-1]),
        "rate_bound": ph.rate_bound,
    }
    return err, sol


def orders(errs, key):
    return [math.log2(e0[key] / e1[key]) for e0, e1 in itertools.pairwise(errs)]


@pytest.mark.parametrize(("name", "theta0"), CASES)
def test_rk4_against_exact_solution_over_50_nutation_periods(name, theta0):
    errs = []
    for dt in RK4_STEPS:
        e, sol = rigid_run(name, theta0, "RK4", dt, 50)
        errs.append(e)
    assert sol.family == FAMILIES[theta0]  # the intended side of the separatrix
    assert errs[0]["t_end"] >= 50 * sol.period * (1 - 1e-9)
    report = {dt: {k: f"{v:.2e}" for k, v in e.items()} for dt, e in zip(RK4_STEPS, errs,
                                                                          strict=True)}
    print(f"\n{name} {sol.family} period {sol.period:.2f} s RK4: {report}")
    for key in ("w", "attitude"):
        for p in orders(errs, key):
            assert RK4_ORDER_STATE[0] <= p <= RK4_ORDER_STATE[1], (key, p)
    for key in ("h_drift", "T_drift"):
        for p in orders(errs, key):
            assert RK4_ORDER_INVARIANTS[0] <= p <= RK4_ORDER_INVARIANTS[1], (key, p)
    # A-priori bounds at each step (not fitted to the results). Phase: RK4's local phase
    # error at rate Omega is (Omega dt)^5 / 120 per step, so after t it is at most
    # (Omega dt)^4 Omega t / 120 rad; the nutation (frequency <= Omega) and the attitude
    # error cannot exceed it (relative w error <= phase error: w moves on its polhode by
    # at most |w| per radian of phase). Invariants: (Omega dt)^6 / 72 per step.
    for dt, e in zip(RK4_STEPS, errs, strict=True):
        om = e["rate_bound"]
        phase = (om * dt) ** 4 * om * e["t_end"] / 120.0
        assert e["w"] <= phase and e["attitude"] <= phase, (dt, e, phase)
        invariant = (om * dt) ** 6 / 72.0 * e["t_end"] / dt
        assert e["h_drift"] <= invariant and e["T_drift"] <= invariant, (dt, e, invariant)


@pytest.mark.parametrize(("name", "theta0"), CASES)
def test_euler_is_first_order_and_gains_energy(name, theta0):
    long = (name, theta0) == ("amaps", 89.0)
    steps = EULER_STEPS_LONG if long else EULER_STEPS_SHORT
    errs = [rigid_run(name, theta0, "Euler", dt, 50 if long else 3)[0] for dt in steps]
    print(f"\n{name} theta0 {theta0} Euler over {50 if long else 3} periods: "
          + str({dt: {k: f"{v:.2e}" for k, v in e.items()} for dt, e in zip(steps, errs,
                                                                            strict=True)}))
    for key in ("w", "attitude", "h_drift", "T_drift"):
        for p in orders(errs, key):
            assert FIRST_ORDER[0] <= p <= FIRST_ORDER[1], (key, p)
    for e in errs:
        # Documented MuJoCo behaviour: Euler is explicit in the gyroscopic terms, so |h|
        # and T grow (h_{n+1} = h_n + dt h_n x w_n has |h_{n+1}| >= |h_n|).
        assert e["h_signed_end"] > 0.0 and e["T_signed_end"] > 0.0


@pytest.mark.parametrize("theta0", [89.0, 10.0])
def test_implicit_is_first_order_and_loses_energy(theta0):
    long = theta0 == 89.0
    steps = EULER_STEPS_LONG if long else EULER_STEPS_SHORT
    errs = [rigid_run("amaps", theta0, "implicit", dt, 50 if long else 3)[0] for dt in steps]
    print(f"\namaps theta0 {theta0} implicit: "
          + str({dt: {k: f"{v:.2e}" for k, v in e.items()} for dt, e in zip(steps, errs,
                                                                            strict=True)}))
    for key in ("w", "attitude", "h_drift", "T_drift"):
        for p in orders(errs, key):
            assert FIRST_ORDER[0] <= p <= FIRST_ORDER[1], (key, p)
    for e in errs:
        # Documented: implicit includes the Coriolis derivatives (a backward-Euler
        # treatment of the gyroscopic terms), which damps: |h| and T fall.
        assert e["h_signed_end"] < 0.0 and e["T_signed_end"] < 0.0


def test_rk4_free_joint_is_fourth_order_too():
    """MuJoCo 4.0: RK4 is 4th order for free-joint orientations as for ball joints
    (pinned by this test). The rigid bus in free flight (its mass centre at rest) must follow
    the same exact solution, at the same orders as the ball joint above."""
    errs = [rigid_run("amaps", 89.0, "RK4", dt, 50, joint="free")[0] for dt in RK4_STEPS]
    for key in ("w", "attitude"):
        for p in orders(errs, key):
            assert RK4_ORDER_STATE[0] <= p <= RK4_ORDER_STATE[1], (key, p)
    ball = rigid_run("amaps", 89.0, "RK4", RK4_STEPS[-1], 50)[0]
    # Pinned (observed with MuJoCo 4.0.1): bitwise the same errors as the ball joint. The
    # mass centre is the bus origin and at rest, so the translation dofs stay exactly zero
    # and the rotational arithmetic is the same; a release that changed the free joint's
    # orientation update would show here first.
    assert errs[-1]["w"] == ball["w"] and errs[-1]["attitude"] == ball["attitude"]
