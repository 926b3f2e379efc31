"""Per-rotor thrust increment from turbulence (paper, "Dryden turbulence thrust
augmentation", eq. dryden_int and T_turb = 1/2 rho [integral]).

The paper projects the gust onto the disk, U(theta, r) = omega r + u cos(theta)
+ v sin(theta), and integrates the load density
f = 2 pi (w / (omega r)) U^2 over the annulus R1 <= r <= R2:

    I = 2 pi^2 w omega (R2^2 - R1^2) + 2 pi^2 (w / omega) (u^2 + v^2) ln(R2/R1)

(annulus_load_integral, exactly as eq. dryden_int writes it).

Dimensions: 2 pi (w / (omega r)) is the thin-aerofoil lift coefficient
C_l = 2 pi alpha of the angle of attack the axial gust adds, so 1/2 rho f is a
lift per unit span *per unit chord* of one blade element, and I sums it over
every azimuth as if a blade sat at each. Taken as a force, 1/2 rho I is about
200 N per m/s of gust on the paper's 0.6 m rotor, far above its ~13 N hover
thrust. A blade of chord c at azimuth theta carries
dT = 1/2 rho c C_l U^2 dr; B blades spread over the azimuth carry, averaged
over a revolution, B/(2 pi) times the azimuth integral. Hence

    T_turb = 1/2 rho (B c / (2 pi)) I
           = 1/2 rho B c pi w [omega (R2^2 - R1^2) + (u^2 + v^2) ln(R2/R1) / omega]

which is the paper's T_turb with the missing factor B c / (2 pi) made
explicit (c the mean chord). An upward gust (w > 0, into a rotor whose thrust
points up) raises the angle of attack and so the thrust.

Guards:
- omega: thrust does not depend on the sense of rotation, so |omega| is used.
  The small-angle model (alpha = w / (omega r)) means nothing on a stopped
  rotor and its ln term grows as 1/omega, so below ROTOR_GUST_OMEGA_FADE_RAD_S
  the increment is faded by (|omega| / omega_fade)^2: continuous, and exactly
  zero at omega = 0.
- R1: ln(R2/R1) diverges for a blade modelled from the axis (R1 = 0), so R1 is
  floored at ROTOR_GUST_ROOT_FLOOR_FRACTION of R2 (1 %: below any real hub).
  R2 <= R1 gives zero.
"""
from __future__ import annotations

import math

from sitl.jit import njit

# 10 rad/s = 95 rpm, far below any flying rotor speed (hover ~1700 rpm).
ROTOR_GUST_OMEGA_FADE_RAD_S = 10.0
ROTOR_GUST_ROOT_FLOOR_FRACTION = 0.01

_TWO_PI_SQ = 2.0 * math.pi * math.pi


@njit(cache=True, _nrt=False, inline="always")
def annulus_load_integral(u_inplane1_m_s, u_inplane2_m_s, w_axial_up_m_s, omega_rad_s, r_root_m, r_tip_m):
    """Paper eq. dryden_int: integral of f over the annulus [r_root, r_tip] x [0, 2 pi].

    Units m^3/s^2 (velocity^2 times area over length). omega must be non-zero
    and r_root > 0; no guards here (rotor_turbulence_thrust_N applies them).
    """
    in_plane_sq = u_inplane1_m_s * u_inplane1_m_s + u_inplane2_m_s * u_inplane2_m_s
    return _TWO_PI_SQ * w_axial_up_m_s * (
        omega_rad_s * (r_tip_m * r_tip_m - r_root_m * r_root_m)
        + in_plane_sq * math.log(r_tip_m / r_root_m) / omega_rad_s
    )


@njit(cache=True, _nrt=False, inline="always")
def rotor_turbulence_thrust_N(u_inplane1_m_s, u_inplane2_m_s, w_axial_up_m_s, omega_rad_s,
                              r_root_m, r_tip_m, rho_kg_m3, blades, mean_chord_m):
    """Turbulence thrust increment of one rotor, N (positive along the rotor's thrust).

    u_inplane1_m_s, u_inplane2_m_s: gust components in the disk plane, m/s (any
    two orthogonal in-plane axes: only u1^2 + u2^2 enters).
    w_axial_up_m_s: gust along the rotor axis, positive in the thrust direction
    (up for a level multirotor), m/s. omega_rad_s: rotor speed, rad/s (sign
    ignored). r_root_m, r_tip_m: blade root (hub) and tip radii, m.
    rho_kg_m3: air density. blades: blade count B. mean_chord_m: mean chord c, m.

    T_turb = 1/2 rho (B c / 2 pi) I with I the paper's eq. dryden_int (see the
    module docstring for the derivation and the guards).
    """
    omega = abs(omega_rad_s)
    if omega <= 0.0:
        return 0.0
    r_root = max(r_root_m, ROTOR_GUST_ROOT_FLOOR_FRACTION * r_tip_m)
    if r_tip_m <= r_root:
        return 0.0
    integral = annulus_load_integral(u_inplane1_m_s, u_inplane2_m_s, w_axial_up_m_s, omega, r_root, r_tip_m)
    thrust = 0.5 * rho_kg_m3 * blades * mean_chord_m / (2.0 * math.pi) * integral
    if omega < ROTOR_GUST_OMEGA_FADE_RAD_S:
        ratio = omega / ROTOR_GUST_OMEGA_FADE_RAD_S
        thrust *= ratio * ratio
    return thrust
