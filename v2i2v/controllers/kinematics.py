"""Longitudinal kinematics shared by the controllers: car-following, arrival at a
point at a chosen time, stopping.

Pure functions of plain numbers. Speeds are in m/s, distances in m, times in s
from now, accelerations in m/s^2 (negative = braking); a deceleration
*argument* (``b_comf``, ``b_max``, ``decel``) is a positive magnitude.
:func:`idm_accel`, :func:`stopping_distance` and :func:`travel_time` also take
numpy arrays, elementwise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

_EPS = 1e-9


@dataclass(frozen=True)
class IDMParams:
    """Intelligent Driver Model parameters."""

    a_max: float = 2.6  # maximum acceleration [m/s^2]
    b_comf: float = 4.5  # comfortable deceleration (positive) [m/s^2]
    min_gap_m: float = 2.5  # standstill gap to the leader [m]
    time_headway_s: float = 1.0  # desired time headway [s]
    delta: float = 4.0  # free-road acceleration exponent [-]


def idm_accel(v, v0, gap, dv, params: IDMParams):
    """IDM acceleration [m/s^2] of a follower.

    ``v`` own speed [m/s]; ``v0`` desired speed [m/s]; ``gap`` bumper-to-bumper
    distance to the leader [m] (``inf`` for a free road); ``dv`` approach rate
    ``v - v_leader`` [m/s]. A gap at or below zero gives a very large
    deceleration: the caller bounds the result by its physical limits.
    """
    p = params
    if not isinstance(v, np.ndarray) and not isinstance(gap, np.ndarray) and not isinstance(dv, np.ndarray) \
            and not isinstance(v0, np.ndarray):
        free = 1.0 - (max(float(v), 0.0) / max(float(v0), _EPS)) ** p.delta
        if gap == math.inf:
            return p.a_max * free
        s_star = p.min_gap_m + max(0.0, v * p.time_headway_s + v * dv / (2.0 * math.sqrt(p.a_max * p.b_comf)))
        return p.a_max * (free - (s_star / max(float(gap), 1e-3)) ** 2)
    v = np.asarray(v, dtype=float)
    gap = np.asarray(gap, dtype=float)
    free = 1.0 - (np.maximum(v, 0.0) / np.maximum(v0, _EPS)) ** p.delta
    s_star = p.min_gap_m + np.maximum(0.0, v * p.time_headway_s + v * dv / (2.0 * math.sqrt(p.a_max * p.b_comf)))
    with np.errstate(divide="ignore", invalid="ignore"):
        interaction = np.where(np.isfinite(gap), (s_star / np.maximum(gap, 1e-3)) ** 2, 0.0)
    a = p.a_max * (free - interaction)
    return float(a) if a.ndim == 0 else a


def stopping_distance(v, decel, reaction_s=0.0):
    """Distance [m] to stop from speed ``v`` [m/s] braking at ``decel`` [m/s^2, > 0]
    after a reaction time ``reaction_s`` [s] at constant speed."""
    v = np.maximum(np.asarray(v, dtype=float), 0.0)
    d = v * reaction_s + v * v / (2.0 * decel)
    return float(d) if d.ndim == 0 else d


def accel_to_stop(v: float, distance: float, b_max: float) -> float:
    """Constant acceleration [m/s^2, <= 0] that stops from ``v`` [m/s] exactly
    ``distance`` [m] ahead, no harder than ``b_max`` [m/s^2, > 0].

    Returns 0 at standstill and ``-b_max`` when the point is reached or passed.
    """
    if v <= 0.0:
        return 0.0
    if distance <= _EPS:
        return -b_max
    return max(-b_max, -v * v / (2.0 * distance))


def travel_time(distance, v, a_max, v_max):
    """Time [s] to cover ``distance`` [m] from speed ``v`` [m/s], accelerating at
    ``a_max`` [m/s^2] up to ``v_max`` [m/s] and cruising after.

    ``a_max = 0`` is constant speed. A vehicle already above ``v_max`` cruises at
    its own speed (the optimistic, earliest reading). Zero or negative distances
    take no time; a vehicle at rest that does not accelerate never arrives (``inf``).
    """
    if not isinstance(distance, np.ndarray) and not isinstance(v, np.ndarray) \
            and not isinstance(a_max, np.ndarray) and not isinstance(v_max, np.ndarray):
        return _travel_time_scalar(float(distance), float(v), float(a_max), float(v_max))
    d = np.maximum(np.asarray(distance, dtype=float), 0.0)
    v = np.maximum(np.asarray(v, dtype=float), 0.0)
    a = np.maximum(np.asarray(a_max, dtype=float), 0.0)
    vm = np.maximum(np.asarray(v_max, dtype=float), v)
    accelerates = a > 0.0
    a_safe = np.where(accelerates, a, 1.0)
    d_acc = (vm * vm - v * v) / (2.0 * a_safe)
    cruising = accelerates & (d > d_acc)
    root = np.sqrt(v * v + 2.0 * a * d) + v
    t_acc = 2.0 * d / np.where(root > 0.0, root, 1.0)  # (sqrt(v^2 + 2ad) - v) / a, stable for a -> 0
    t_acc = np.where(root > 0.0, t_acc, np.inf)
    t_cruise = (vm - v) / a_safe + (d - d_acc) / np.where(vm > 0.0, vm, 1.0)
    t = np.where(cruising, t_cruise, t_acc)
    t = np.where(d <= 0.0, 0.0, t)
    return float(t) if t.ndim == 0 else t


def _travel_time_scalar(d: float, v: float, a: float, vm: float) -> float:
    if d <= 0.0:
        return 0.0
    v = max(v, 0.0)
    a = max(a, 0.0)
    vm = max(vm, v)
    d_acc = (vm * vm - v * v) / (2.0 * a) if a > 0.0 else math.inf
    if d <= d_acc:
        root = math.sqrt(v * v + 2.0 * a * d) + v
        return 2.0 * d / root if root > 0.0 else math.inf
    return (vm - v) / a + (d - d_acc) / vm


def _arrival(v: float, distance: float, t_arrive: float, v_max: float, a_max: float, b_comf: float,
             dt: float | None, v_creep: float) -> tuple[float, float]:
    """(acceleration now, speed at the point) of the profile :func:`accel_to_arrive` follows."""
    d, T = distance, t_arrive
    v = max(v, 0.0)
    step = (lambda target: (target - v) / dt) if dt else (lambda target: math.inf if target > v else -math.inf)
    to_limit = min(a_max, max(-b_comf, step(v_max)))

    def stop_at_point() -> tuple[float, float]:
        if v < 0.1 * v_creep:  # (nearly) standing: stand still
            return (-v / dt if dt else 0.0), 0.0
        return -v * v / (2.0 * max(d, _EPS)), 0.0

    if d <= _EPS:
        return (stop_at_point() if T > 1e-6 else (to_limit, v))
    t_early = travel_time(d, v, a_max, v_max)
    if T <= t_early + 1e-6:
        # Cannot be early: go as fast as allowed.
        v_arr = min(max(v_max, v), math.sqrt(v * v + 2.0 * a_max * d))
        return to_limit, v_arr
    if v < v_max and T <= 2.0 * d / (v_max + v):
        # Accelerate gently to v_max, then cruise, passing the point at T.
        return min(a_max, (v_max - v) ** 2 / (2.0 * (v_max * T - d))), v_max
    if v * T <= d:
        # Constant acceleration, arriving at T below v_max (unless that is a creep).
        v_f = 2.0 * d / T - v
        return (2.0 * (d - v * T) / (T * T), v_f) if v_f >= v_creep else stop_at_point()
    # Too early at the current speed: brake at b_comf to a cruise speed v_c that arrives at T.
    b = b_comf
    disc = (v - b * T) ** 2 + 2.0 * b * d - v * v
    v_c = (v - b * T) + math.sqrt(disc) if disc >= 0.0 else -1.0
    if v_c >= v_creep:
        return max(-b, step(v_c)), v_c
    # Waiting that long means stopping: stop at the point (harder than b_comf if it is close).
    return stop_at_point()


def accel_to_arrive(v: float, distance: float, t_arrive: float, v_max: float, a_max: float, b_comf: float,
                    dt: float | None = None, v_creep: float = 1.0) -> float:
    """Acceleration now [m/s^2] so a vehicle at ``v`` [m/s] reaches a point
    ``distance`` [m] ahead no earlier than ``t_arrive`` [s from now].

    The profile, re-evaluated every step, is the first that applies of:

    - the point cannot be reached by ``t_arrive``: accelerate at ``a_max`` up to ``v_max``;
    - accelerate gently, then cruise at ``v_max``, passing the point at ``t_arrive``;
    - constant acceleration arriving at ``t_arrive`` below ``v_max``;
    - brake at ``b_comf`` [m/s^2, > 0] to a lower cruise speed that arrives at ``t_arrive``;
    - where those would arrive slower than ``v_creep`` [m/s]: stop at the point (harder
      than ``b_comf`` when it is close: the caller bounds it by the vehicle's emergency
      deceleration) and stand; it sets off again once a start from rest arrives in time.

    With ``dt`` [s] (the step the command holds for) a target speed is approached
    without overshoot in that step.
    """
    return _arrival(v, distance, t_arrive, v_max, a_max, b_comf, dt, v_creep)[0]


def arrival_speed(v: float, distance: float, t_arrive: float, v_max: float, a_max: float, b_comf: float,
                  v_creep: float = 1.0) -> float:
    """Speed [m/s] at the point under the profile of :func:`accel_to_arrive` (same arguments)."""
    return _arrival(v, distance, t_arrive, v_max, a_max, b_comf, None, v_creep)[1]
