#!/usr/bin/env python3
"""The same `nominal` P+I loop as servotest's, in Python: the tool our users
would otherwise reach for. G_p = 2900/(s^2+110s+2000) discretised by SciPy
(ZOH, D = 20 ms), the thesis's P+I velocity form, a 0.9 V square wave at
0.4 Hz, one tick at a time in a Python loop (as a controller must run), and,
for reference, python-control's vectorised closed-loop simulation.

Usage: python3 benches/python_pi_loop.py [TICKS]   (needs numpy, scipy, control)
Compare with: cargo bench --bench tick -- nominal/pi
"""
import sys
import time

import numpy as np
import scipy.signal as sg

ticks = int(sys.argv[1]) if len(sys.argv) > 1 else 1_000_000
D = 0.02
A = np.array([[0.0, 1.0], [-2000.0, -110.0]])
B = np.array([[0.0], [1.0]])
C = np.array([[2900.0, 0.0]])
Ad, Bd, Cd, _, _ = sg.cont2discrete((A, B, C, np.zeros((1, 1))), D, method="zoh")
a00, a01, a10, a11 = Ad[0, 0], Ad[0, 1], Ad[1, 0], Ad[1, 1]
b0, b1 = Bd[0, 0], Bd[1, 0]
c0, c1 = Cd[0, 0], Cd[0, 1]
kp, ki = 2.0, 24.0
cc = kp - ki * D


def loop_scalar(n):
    x0 = x1 = 0.0
    u_prev = e_prev = 0.0
    y = 0.0
    for k in range(n):
        y = c0 * x0 + c1 * x1
        r = 0.9 if (k // 62) % 2 == 0 else -0.9
        e = r - y
        u = u_prev + kp * e - cc * e_prev
        u = 10.0 if u > 10.0 else (-10.0 if u < -10.0 else u)
        u_prev, e_prev = u, e
        x0, x1 = a00 * x0 + a01 * x1 + b0 * u, a10 * x0 + a11 * x1 + b1 * u
    return y


t0 = time.perf_counter()
loop_scalar(ticks)
dt = time.perf_counter() - t0
print(f"python scalar loop: {ticks} ticks in {dt:.3f} s = {ticks / dt / 1e6:.3f} M ticks/s")

try:
    import control

    n = min(ticks, 200_000)
    gp = control.c2d(control.tf([2900], [1, 110, 2000]), D, method="zoh")
    pi = control.tf([kp, -cc], [1, -1], D)
    cl = control.feedback(pi * gp, 1)
    t = np.arange(n) * D
    r = np.where((np.arange(n) // 62) % 2 == 0, 0.9, -0.9)
    t0 = time.perf_counter()
    control.forced_response(cl, T=t, U=r)
    dt = time.perf_counter() - t0
    print(f"python-control forced_response (vectorised, whole record at once): {n} ticks in {dt:.3f} s = {n / dt / 1e6:.3f} M ticks/s")
except ImportError:
    print("python-control not installed: skipped the vectorised reference")
