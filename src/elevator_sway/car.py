"""The car: a rigid body with lateral displacement y_c and rotation theta (MODEL.md §1, §5).

A point a height s above the car centre moves y_c + s theta: upper shoes and
rope hitch at s = +h_T, lower shoes at s = -h_B. Shoe forces here are the
total forces of each shoe on the car (elastic law plus dashpot): a left shoe
pushes the car by +F_L, a right shoe by -F_R.

    m_c y_c''  = F_rope + (F_L1 - F_R1) + (F_L2 - F_R2) + F_act
    J_c theta'' = h_T F_rope - T(1) h_T theta + h_T (F_L1 - F_R1) - h_B (F_L2 - F_R2) + M_act

The term -T(1) h_T theta is the restoring moment of the vertical rope pull at
the hitch **[choice; switch ``rope_hitch_moment``]**.
"""
from __future__ import annotations

from numba import njit

__all__ = ["car_accelerations", "shoe_positions"]


@njit(cache=True, inline='always')
def shoe_positions(y_c, theta, h_T, h_B):
    """Lateral positions of the upper (y_1) and lower (y_2) shoe levels [m]."""
    return y_c + h_T * theta, y_c - h_B * theta


@njit(cache=True, inline='always')
def car_accelerations(F_rope, T_hitch, theta, F_L1, F_R1, F_L2, F_R2, F_act, M_act,
                      m_car, J_car, h_T, h_B, hitch_moment):
    """Lateral [m/s2] and angular [rad/s2] accelerations of the car."""
    net_upper = F_L1 - F_R1
    net_lower = F_L2 - F_R2
    y_acc = (F_rope + net_upper + net_lower + F_act) / m_car
    moment = h_T * F_rope + h_T * net_upper - h_B * net_lower + M_act
    if hitch_moment:
        moment -= T_hitch * h_T * theta
    return y_acc, moment / J_car
