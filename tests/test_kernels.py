"""The scalar kernels of analytic.slug (one home per slug equation) and the disk cache
of the compiled right-hand side built from them."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from analytic import _jit, slug
from analytic.config import case_config

EPS = np.finfo(float).eps
CFG = case_config("K")
LAWS = sorted(slug.FRICTION_LAWS)


# ------------------------------------------------------------------ thin-ring moments
def test_ring_moments_derivative_identities_and_alpha_average(rng):
    """dIx/da = 2 Pxy, dIy/da = -2 Pxy, dPxy/da = Iy - Ix (central differences), and the
    alpha-average <Ix> = <Iy> = Iz/2, <Pxy> = 0 (the energy sink's polhode inertia)."""
    beta, scale = CFG.slug_angle_rad, CFG.ring_inertia_scale_kg_m2
    h = 1e-5
    for a in rng.uniform(-math.pi, math.pi, 6):
        ix, iy, iz, pxy = slug.ring_moments(a, beta, scale)
        up = slug.ring_moments(a + h, beta, scale)
        dn = slug.ring_moments(a - h, beta, scale)
        d = [(u - v) / (2 * h) for u, v in zip(up, dn, strict=True)]
        # Central difference: truncation (h^2/6) |f'''| ~ 2e-11 of the scale 4 beta scale,
        # rounding eps * scale / h ~ 1e-11 of it; 1e-9 leaves a factor 50.
        tol = 1e-9 * 4.0 * beta * scale
        assert d[0] == pytest.approx(2.0 * pxy, abs=tol)
        assert d[1] == pytest.approx(-2.0 * pxy, abs=tol)
        assert d[3] == pytest.approx(iy - ix, abs=tol)
        assert d[2] == 0.0 and iz == 4.0 * scale * beta
    alphas = np.arange(256) * (2.0 * math.pi / 256)
    ix, iy, iz, pxy = slug.thin_ring_moments(alphas, beta, scale)
    assert iz.shape == alphas.shape
    # The periodic trapezoid rule is exact for these trigonometric polynomials (degree 2
    # << 256): rounding only.
    assert ix.mean() == pytest.approx(iz[0] / 2.0, rel=1e-13)
    assert iy.mean() == pytest.approx(iz[0] / 2.0, rel=1e-13)
    assert abs(pxy.mean()) < 1e-13 * iz[0]


# ------------------------------------------------------------------ friction laws
@pytest.mark.parametrize("name", LAWS)
def test_friction_law_power_slope_and_sign(name):
    law = slug.friction_law(name)
    k = law.coefficient(CFG.density_kg_m3, CFG.viscosity_m2_s, CFG.ring_radius_m,
                        CFG.slug_angle_rad, CFG.tube_diameter_ratio)
    ac = law.crossover_rate(CFG.viscosity_m2_s, CFG.ring_radius_m, CFG.tube_diameter_ratio)
    assert k > 0.0 and ac >= 0.0
    # The rates include both sides of a_c (~2.3e-3 rad/s for laminar-turbulent), away
    # from it by far more than the difference step.
    for v in (-3.0, -0.2, -1e-6, 1e-6, 0.05, 2.5):
        q, p = law.law(v, k, ac)
        assert q * v < 0.0  # the torque opposes the slip
        # P = -Q a': the two are different roundings of one product, 4 ulp.
        assert p == pytest.approx(-q * v, rel=4 * EPS)
        h = 1e-6 * abs(v)
        num = (law.law(v + h, k, ac)[0] - law.law(v - h, k, ac)[0]) / (2 * h)
        # Central difference at relative step 1e-6: truncation ~1e-12 relative, rounding
        # ~eps/1e-6 = 2e-10 relative; 1e-8 leaves a factor 50.
        assert float(law.slope(v, k, ac)) == pytest.approx(num, rel=1e-8)
    for v in (-3.0, -0.2, -1e-6, 0.0, 1e-6, 0.05, 2.5, math.nan):
        q, p = law.law(v, k, ac)
        qc, pc = law.callback_law(v, k, ac)
        # The MuJoCo callback's evaluation of the same law: a few roundings apart (4 ulp).
        assert qc == pytest.approx(q, rel=4 * EPS, abs=0.0, nan_ok=True)
        assert pc == pytest.approx(p, rel=4 * EPS, abs=0.0, nan_ok=True)
    q0, p0 = law.law(0.0, k, ac)
    assert q0 == 0.0 and p0 == 0.0
    assert all(math.isnan(x) for x in law.law(math.nan, k, ac))


def test_blasius_law_is_the_written_formula():
    """Against the law written out independently (a test oracle, not the kernel)."""
    k = CFG.blasius_K
    for v in (-4.0, -0.3, 0.01, 1.7):
        q, p = slug.blasius_law(v, k)
        assert q == pytest.approx(-k * math.copysign(abs(v) ** (7 / 4), v), rel=2 * EPS)
        assert p == pytest.approx(k * abs(v) ** (11 / 4), rel=2 * EPS)
        assert slug.blasius_law_slope(v, k) == pytest.approx(
            -(7 / 4) * k * abs(v) ** (3 / 4), rel=2 * EPS)


# --------------------------------------------------------- the laminar-turbulent law
def _lt_params(cfg=CFG):
    k = cfg.blasius_K
    ac = slug.laminar_turbulent_crossover_rate(cfg.viscosity_m2_s, cfg.ring_radius_m,
                                               cfg.tube_diameter_ratio)
    return k, ac


def test_laminar_turbulent_crossover_reynolds_number():
    """Rn_c solves 64/Rn = 0.316 Rn^(-1/4) (found by bisection here, not the closed form),
    and a_c is the rate with Rn(a_c) = Rn_c."""
    from scipy.optimize import brentq

    rn = brentq(lambda x: 64.0 / x - 0.316 * x ** -0.25, 100.0, 1e4, xtol=1e-12)
    # brentq to xtol 1e-12 on a root near 1189: the kernel's closed form agrees to rounding.
    assert slug.LAMINAR_TURBULENT_RN == pytest.approx(rn, rel=1e-12)
    assert 1189.0 < slug.LAMINAR_TURBULENT_RN < 1190.0
    _, ac = _lt_params()
    rn_ac = float(slug.reynolds_number(ac, CFG.ring_radius_m, CFG.tube_diameter_ratio,
                                       CFG.viscosity_m2_s))
    assert rn_ac == pytest.approx(rn, rel=4 * EPS)  # two products and a quotient


def test_laminar_turbulent_is_continuous_at_the_crossover():
    """Q and P continuous at |a'| = a_c (the two sides 1e-12 relative apart meet to that
    order); the slope jumps by 7/4 there (a C^0 law)."""
    k, ac = _lt_params()
    law = slug.laminar_turbulent_law
    for s in (1.0, -1.0):
        below = law(s * ac * (1 - 1e-12), k, ac)
        above = law(s * ac * (1 + 1e-12), k, ac)
        at = law(s * ac, k, ac)
        # Q changes by |dQ/da'| * 2e-12 a_c <= 1.75 * 2e-12 |Q|; P by 2.75 * 2e-12 |P|.
        assert below[0] == pytest.approx(above[0], rel=4e-12)
        assert below[1] == pytest.approx(above[1], rel=6e-12)
        assert below[0] == pytest.approx(at[0], rel=4e-12)
        lo = slug.laminar_turbulent_law_slope(s * ac * (1 - 1e-9), k, ac)
        hi = slug.laminar_turbulent_law_slope(s * ac * (1 + 1e-9), k, ac)
        # Each slope is smooth on its side; 1e-9 away the (7/4) |a'|^(3/4) side moves
        # by 0.75e-9 relative.
        assert hi / lo == pytest.approx(1.75, rel=2e-9)


def test_laminar_limit_is_hagen_poiseuille():
    """Below a_c the torque is the Hagen-Poiseuille wall shear written out: f = 64/Rn,
    tau0 = (f/4) rho v^2/2 on the wetted area pi D R beta at lever arm R, i.e.
    Q = -8 pi rho nu_f beta R^3 a' (independent of the Blasius K)."""
    k, ac = _lt_params()
    rho, nu_f, beta, r = (CFG.density_kg_m3, CFG.viscosity_m2_s, CFG.slug_angle_rad,
                          CFG.ring_radius_m)
    d = CFG.tube_diameter_ratio * r
    for v in (-0.9 * ac, -1e-3 * ac, 1e-7, 0.5 * ac):
        vel = r * v
        rn = abs(vel) * d / nu_f
        tau0 = (64.0 / rn) / 4.0 * rho * vel * vel / 2.0
        q_ref = -math.copysign(tau0 * math.pi * d * r * beta * r, v)
        q, p = slug.laminar_turbulent_law(v, k, ac)
        # K a_c^(3/4) against 8 pi rho nu_f beta R^3: a dozen roundings, 1e-13.
        assert q == pytest.approx(q_ref, rel=1e-13)
        assert p == pytest.approx(-q_ref * v, rel=1e-13)
    assert k * ac**0.75 == pytest.approx(8 * math.pi * rho * nu_f * beta * r**3, rel=1e-13)


def test_turbulent_limit_is_blasius_bitwise(rng):
    """At and above a_c the law is blasius_law, bit for bit (also in numba and on arrays)."""
    import numba as nb

    k, ac = _lt_params()
    v = np.concatenate([[ac, -ac], ac * np.exp(rng.uniform(0.0, 8.0, 40))
                        * rng.choice([-1.0, 1.0], 40)])
    q, p = slug.laminar_turbulent_law(v, k, ac)
    qb, pb = slug.blasius_law(v, k)
    assert np.array_equal(q, qb) and np.array_equal(p, pb)
    lt = nb.njit(slug.laminar_turbulent_law)
    for x in v[:10]:
        assert lt(x, k, ac) == tuple(float(y) for y in slug.blasius_law(x, k))
    sl = slug.laminar_turbulent_law_slope(v, k, ac)
    assert np.allclose(sl, slug.blasius_law_slope(v, k), rtol=2 * EPS, atol=0.0)
    # A zero crossover rate is Blasius at every rate but 0 (0/0 there: not a use).
    assert slug.laminar_turbulent_law(0.3, k, 0.0) == slug.blasius_law(0.3, k)


def test_kernels_compile_for_numba_and_agree_bitwise_with_python(rng):
    """The same source in numba nopython code and in plain Python: the same operations,
    the same C library calls, bitwise equal results."""
    import numba as nb

    ring = nb.njit(slug.ring_moments)
    law = nb.njit(slug.blasius_law)
    roots = nb.njit(slug.blasius_law_roots)
    beta, scale, k = CFG.slug_angle_rad, CFG.ring_inertia_scale_kg_m2, CFG.blasius_K
    for a in rng.normal(0.0, 3.0, 50):
        assert ring(a, beta, scale) == tuple(float(x) for x in slug.ring_moments(a, beta, scale))
        assert law(a, k) == tuple(float(x) for x in slug.blasius_law(a, k))
        assert roots(a, k) == slug.blasius_law_roots(a, k)
    lt = nb.njit(slug.laminar_turbulent_law)
    k, ac = _lt_params()
    for a in rng.normal(0.0, 3.0, 20) * rng.choice([1.0, 1e-3], 20):
        assert lt(a, k, ac) == tuple(float(x) for x in slug.laminar_turbulent_law(a, k, ac))


# ------------------------------------------------------------------ config resolution
def test_the_config_resolves_the_law_once_and_the_rhs_uses_it():
    from analytic import discrete_model as dm

    assert CFG.friction is slug.FRICTION_LAWS["blasius"]
    assert CFG.friction_coefficient == CFG.blasius_K
    p = dm.params_vector(CFG, "full")
    assert p[dm.P_K] == CFG.friction_coefficient
    y = dm.initial_state(CFG, "full")
    y[dm.IDX_P] += 0.3 * CFG.slug_Iz_kg_m2  # a slipping slug: the law is exercised
    _, adot = dm.body_rates(y, p)
    dy = dm.derivative_numpy(0.0, y, p, friction_law="blasius")
    assert dy[dm.IDX_E] == slug.blasius_law(adot, p[dm.P_K])[1]


def test_source_key_depends_on_the_law_and_the_source():
    from analytic import discrete_model as dm

    a = _jit.source_key("blasius", dm, slug)
    assert a == _jit.source_key("blasius", dm, slug)  # deterministic
    assert a != _jit.source_key("other", dm, slug)
    assert a != _jit.source_key("blasius", dm)
    assert 0 <= a < 2**62


# ------------------------------------------------------------------ disk cache
_PROBE = """
import json, sys
import numpy as np
from analytic import discrete_model as dm
from analytic.config import case_config
from analytic.integrate import integrate
c = dm.compiled()
tr = integrate(case_config("K"), t_end_s=5.0)
p = dm.params_vector(case_config("K"), "full")
w, a, e = np.zeros((len(tr.y), 3)), np.zeros(len(tr.y)), np.zeros(len(tr.y))
c.rates_batch_into(w, a, e, np.ascontiguousarray(tr.y), p)
print(json.dumps({"source": c.source, "numba": "numba" in sys.modules,
                  "y_end": tr.y[-1].tolist(), "batch": [w.tolist(), a.tolist(), e.tolist()]}))
"""


def test_a_fresh_process_loads_the_compiled_right_hand_side_without_numba(tmp_path):
    """Two fresh processes sharing an AMAPS_MJ_CACHE_DIR: the first compiles with numba
    and writes the two native entries (right-hand side, batch evaluator), the second
    loads both without importing numba (no new file) and integrates and evaluates to
    the bitwise same numbers: the same machine code."""
    env = dict(os.environ, AMAPS_MJ_CACHE_DIR=str(tmp_path / "native"))

    def run():
        out = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True,
                             text=True, check=True, cwd=tmp_path)
        files = sorted(p.name for p in (tmp_path / "native").rglob("*") if p.is_file())
        return json.loads(out.stdout.strip().splitlines()[-1]), files

    first, files_first = run()
    assert first["source"] == "numba" and first["numba"]
    assert len([f for f in files_first if f.endswith(".nbo")]) == 2  # rhs and batch
    second, files_second = run()
    assert second["source"] == "native cache" and not second["numba"]
    assert files_second == files_first
    assert second["y_end"] == first["y_end"]
    assert second["batch"] == first["batch"]


_TWO_LAWS = """
import ctypes, dataclasses, json, sys
import numpy as np
from analytic import discrete_model as dm, energy_sink as es
from analytic.config import case_config
out = {}
for law in sys.argv[1:]:
    cfg = dataclasses.replace(case_config("K"), friction_law=law)
    p = dm.params_vector(cfg, "full")
    y = dm.initial_state(cfg, "full")
    y[dm.IDX_P] += cfg.slug_Iz_kg_m2 * 5e-4  # a' = 5e-4 rad/s < a_c: laminar
    f = ctypes.CFUNCTYPE(None, *[ctypes.c_void_p, ctypes.c_double, ctypes.c_void_p,
                                 ctypes.c_void_p])(dm.compiled(law).address)
    dy = np.zeros(dm.N_STATE)
    f(dy.ctypes.data, 0.0, y.ctypes.data, p.ctypes.data)
    ref = dm.derivative_numpy(0.0, y, p, friction_law=law)
    st = np.array([[0.0, 5e-4]])
    e, _ = es._cycle_runner(law)(st, np.zeros((5, 3)), np.zeros(5), 0.1, 1, 100.0, 1.0,
                                 p[dm.P_K], 1.0, p[dm.P_AC])
    adot = dm.body_rates(y, p)[1]
    pw = float(cfg.friction.law(adot, p[dm.P_K], p[dm.P_AC])[1])
    p5 = float(cfg.friction.law(5e-4, p[dm.P_K], p[dm.P_AC])[1])
    out[law] = [float(dy[dm.IDX_E]), float(ref[dm.IDX_E]), pw, float(e[0, 0]), p5]
print(json.dumps(out))
"""


def test_two_laws_in_one_process_each_run_their_own_compiled_code(tmp_path):
    """Fresh processes sharing a NUMBA_CACHE_DIR (the energy sink) and an
    AMAPS_MJ_CACHE_DIR (the right-hand side's native entries) compile or load the
    right-hand side and the energy sink's cycle runner of both laws: each law's compiled
    power equals its Python kernel's (laminar and Blasius differ by 2x at this rate).
    Failed before the copies carried the key in their names (analytic._jit): the second
    law loaded from the cache ran the first law's code."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"),
               AMAPS_MJ_CACHE_DIR=str(tmp_path / "native"))
    # Each law compiled first in a process of its own (the same numba counters), then
    # both loaded from the cache in one process, in both orders.
    for order in ([LAWS[0]], [LAWS[1]], LAWS, LAWS[::-1]):
        res = json.loads(subprocess.run(
            [sys.executable, "-c", _TWO_LAWS, *order], env=env, capture_output=True,
            text=True, check=True, cwd=tmp_path).stdout.strip().splitlines()[-1])
        for law, (rhs, py, pw, sink, p5) in res.items():
            assert rhs == py == pw, (order, law)
            # The sink's slug (Iz = 400 kg m^2 here, no forcing) over 2 RK4 steps of
            # 0.1 s at a' = 5e-4 rad/s: it decelerates by ~1e-4 relative, so the energy
            # is P times 0.2 s to 1e-3.
            assert sink == pytest.approx(0.2 * p5, rel=1e-3), (order, law)
        if len(res) == 2:
            assert res["blasius"][0] != res["laminar-turbulent"][0]
