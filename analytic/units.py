"""Unit conversions from the paper's US customary units to SI, in one place.

The paper prints moments of inertia in slug ft^2 (= lb ft s^2), lengths in ft,
density in lb s^2 / in^4, kinematic viscosity in in^2 / s and spin rates in
rad / min. Every conversion factor below is exact by definition of the units
(international foot and pound-force).
"""

FT_M = 0.3048
"""1 ft in m (exact)."""
IN_M = 0.0254
"""1 in in m (exact)."""
LBF_N = 4.4482216152605
"""1 lbf in N (exact: 0.45359237 kg * 9.80665 m/s^2)."""
SLUG_KG = LBF_N / FT_M
"""1 slug = 1 lbf s^2 / ft in kg (14.5939 kg)."""
SLUG_FT2_KG_M2 = SLUG_KG * FT_M**2
"""1 slug ft^2 = 1 lb ft s^2 in kg m^2 (1.3558179 kg m^2)."""
LB_S2_PER_IN4_KG_M3 = LBF_N / IN_M**4
"""1 lb s^2 / in^4 (a mass density) in kg / m^3."""
IN2_PER_S_M2_PER_S = IN_M**2
"""1 in^2 / s in m^2 / s."""
RAD_PER_MIN_RAD_PER_S = 1.0 / 60.0
"""1 rad / min in rad / s."""
LB_FT_S74_N_M_S74 = LBF_N * FT_M
"""1 lb ft s^(7/4) (the unit of the Blasius coefficient K) in N m s^(7/4)."""
