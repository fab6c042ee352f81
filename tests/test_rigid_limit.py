"""With the fluid density scaled toward zero, both fidelities follow the exact rigid
solution (analytic.rigid_exact, an independent closed form)."""

import math

import numpy as np
import pytest

from analytic import discrete_model as dm
from analytic.config import case_config
from analytic.integrate import integrate
from analytic.rigid_exact import RigidSolution, rotation_angle


@pytest.mark.parametrize("fidelity", ["paper", "full"])
@pytest.mark.parametrize("theta0_deg", [60.0, 89.0, 10.0])
def test_vanishing_slug_follows_the_exact_rigid_solution(fidelity, theta0_deg):
    """Density 1e-12 of mercury: the slug's inertia (~1e-12 of A) and friction are
    negligible, so the body follows Euler's torque-free solution with (B, C, A) on
    (x, y, z). theta0 = 60 and 89 deg lie on the minor-axis side, 10 deg on the
    major-axis side.

    Tolerances: the slug perturbs the rates by ~1e-12 relative; DOP853 at rtol 1e-12
    over ~10 nutation periods carries a global error ~1e-10; 1e-8 of |w| and 1e-8 rad
    of attitude leave room for the error growth of a rotation (linear in time).
    """
    cfg = case_config("K", density_kg_m3=case_config("K").density_kg_m3 * 1e-12,
                      theta0_rad=math.radians(theta0_deg))
    p = dm.params_vector(cfg, fidelity)
    y0 = dm.initial_state(cfg, fidelity)
    w0, _ = dm.body_rates(y0, p)
    exact = RigidSolution((cfg.B_kg_m2, cfg.C_kg_m2, cfg.A_kg_m2), w0, q0=y0[dm.IDX_Q])
    t_end = 10 * exact.period
    run = integrate(cfg, fidelity, t_end_s=t_end, sample_dt_s=exact.period / 16, rtol=1e-12)
    w_run = np.column_stack([run.columns[k] for k in ("wx_rad_s", "wy_rad_s", "wz_rad_s")])
    w_ref = exact.omega(run.t)
    wmag = np.linalg.norm(w0)
    np.testing.assert_array_less(np.linalg.norm(w_run - w_ref, axis=1), 1e-8 * wmag)
    q_run = run.y[:, dm.IDX_Q]
    ang = rotation_angle(q_run, exact.quat(run.t))
    assert np.max(ang) < 1e-8
    expected_family = "major" if theta0_deg < 20 else "minor"  # 2T/H^2 vs 1/B
    assert exact.family == expected_family
