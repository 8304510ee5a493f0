#!/usr/bin/python3
"""Stability bounds of the engine's two integrators on a damped oscillator x'' = -w^2 x - 2 z w x'.

Prints the largest w dt for which the spectral radius of one step's linear map stays <= 1, for
Gear's six-value predictor-corrector (Allen & Tildesley 1987, app. E; c0 = 3/20, the engine's
choice with damped contacts, or 3/16) and velocity Verlet as engine/integrator.cpp runs it (the
force sees the half-step velocity). docs/theory.md, "Time step", quotes its output.
Run with Debian's interpreter, which has numpy: /usr/bin/python3 stability_bounds.py
"""
from math import comb

import numpy as np

C_REST = [251 / 360, 1, 11 / 18, 1 / 6, 1 / 60]
PASCAL = np.array([[comb(j, i) if j >= i else 0 for j in range(6)] for i in range(6)], float)


def gear_radius(w_dt, zeta, c0):
    # Scaled derivatives r_k = dt^k / k! x^(k): r2 of the force is -(w dt)^2/2 r0 - zeta w dt r1.
    c = np.array([c0] + C_REST)
    force = np.zeros(6)
    force[0], force[1] = -w_dt ** 2 / 2, -zeta * w_dt
    step = PASCAL + np.outer(c, force @ PASCAL - PASCAL[2])
    return max(abs(np.linalg.eigvals(step)))


def verlet_radius(w_dt, zeta):
    def step(state):
        x, v, a = state
        v = v + w_dt / 2 * a
        x = x + w_dt * v
        a = -x - 2 * zeta * v
        return np.array([x, v + w_dt / 2 * a, a])
    return max(abs(np.linalg.eigvals(np.column_stack([step(e) for e in np.eye(3)]))))


def bound(radius):
    w_dt = 1e-3
    while radius(w_dt) <= 1 + 1e-12:
        w_dt += 1e-3
    return w_dt - 1e-3


if __name__ == "__main__":
    print("zeta  gear5(c0=3/20)  gear5(c0=3/16)  velocity_verlet")
    for zeta in (0.0, 0.2, 0.3, 0.37, 0.5):
        print(f"{zeta:4}  {bound(lambda h: gear_radius(h, zeta, 3 / 20)):14.3f}  "
              f"{bound(lambda h: gear_radius(h, zeta, 3 / 16)):14.3f}  "
              f"{bound(lambda h: verlet_radius(h, zeta)):15.3f}")
