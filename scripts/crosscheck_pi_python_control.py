#!/usr/bin/env python3
"""Cross-check: P+I on `nominal` against python-control's discrete closed loop.

Usage: servotest run elastic --specimen al-d10 --controller pi --rig nominal --set cycles=16 --db X
       servotest export ID --csv run.csv --db X
       python3 scripts/crosscheck_pi_python_control.py run.csv
Needs: pip install control numpy scipy. Not part of CI (no network there).
"""
import csv
import sys

import control
import numpy as np

D = 0.02
rows = list(csv.DictReader(open(sys.argv[1])))
t = np.array([float(r["t_s"]) for r in rows])
load = np.array([float(r["load_v"]) for r in rows])
demand = np.array([float(r["demand_v"]) for r in rows])

gp = control.c2d(control.tf([2900], [1, 110, 2000]), D, method="zoh")
kp, ki = 2.0, 24.0
# C(z) = (kp - (kp - ki D) z^-1) / (1 - z^-1) = (kp z - (kp - ki D)) / (z - 1)
pi = control.tf([kp, -(kp - ki * D)], [1, -1], D)
cl = control.feedback(pi * gp, 1)
resp = control.forced_response(cl, T=t, U=demand)
worst = np.max(np.abs(resp.outputs - load))
print(f"ticks {len(t)}, worst |y_servotest - y_python_control| = {worst:.3e} V")
sys.exit(0 if worst < 1e-5 else 1)
