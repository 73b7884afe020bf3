#!/usr/bin/env python3
"""Fits the gripper's tracking response (crisp_env::motion::Tracking) to the authors' pick demo.

The authors' published pick demo, step by step: the norm of the clipped xyz action and the
gripper's displacement in metres (two runs of consecutive steps, each starting from rest).
The model: each step the target is put `0.05 * a` from where the gripper is, and the gripper
follows it through `x'' = w^2 (r - x) - 2 zeta w x'`, `w = 1 / tau`, integrated exactly over
20 substeps of 0.002 s. A grid search over tau and zeta minimizes the squared error.

    python3 scripts/fit_tracking.py        # prints the fit and the response it implies
"""
import numpy as np

APPROACH = [(1.39, .039), (1.15, .040), (.91, .031), (.73, .025), (.58, .020), (.46, .016), (.37, .012),
            (.29, .010), (.23, .008), (.18, .006), (.15, .005)]
CARRY = [(1.62, .047), (1.45, .049), (1.30, .043), (1.07, .036), (.85, .029), (.68, .023)]
SUBSTEPS, DT, SCALE = 20, 0.002, 0.05


def transition(tau, zeta, h):
    w = 1.0 / tau
    a = np.array([[0.0, 1.0], [-w * w, -2.0 * zeta * w]]) * h
    k = max(0, int(np.ceil(np.log2(np.abs(a).max())))) + 4
    m = a / 2 ** k
    out, term = np.eye(2), np.eye(2)
    for i in range(1, 13):
        term = term @ m / i
        out = out + term
    for _ in range(k):
        out = out @ out
    return out


def run(actions, tau, zeta):
    m = transition(tau, zeta, DT)
    x = v = 0.0
    out = []
    for a in actions:
        start, r = x, x + SCALE * a
        for _ in range(SUBSTEPS):
            e, v = m @ np.array([x - r, v])
            x = r + e
        out.append(x - start)
    return np.array(out)


def error(tau, zeta):
    return sum(((run([s[0] for s in seg], tau, zeta) - np.array([s[1] for s in seg])) ** 2).sum() for seg in (APPROACH, CARRY))


best = min((error(t, z), t, z) for t in np.linspace(0.01, 0.04, 61) for z in np.linspace(0.5, 1.5, 41))
_, tau, zeta = best
worst = max(np.abs(run([s[0] for s in seg], tau, zeta) - np.array([s[1] for s in seg])).max() for seg in (APPROACH, CARRY))
print(f"time_constant = {tau:.4f} s, damping_ratio = {zeta:.3f}; largest error {1000 * worst:.1f} mm per step")
for name, seg in (("approach", APPROACH), ("carry", CARRY)):
    fit = run([s[0] for s in seg], tau, zeta)
    print(name, "fit (mm):", " ".join(f"{1000 * d:.1f}" for d in fit))
    print(name, "demo (mm):", " ".join(f"{1000 * s[1]:.1f}" for s in seg))
full = run([1, 1, 1, 1, 1, 0, 0, 0], tau, zeta)
print("full action on one axis from rest, then 0 (mm):", " ".join(f"{1000 * d:.1f}" for d in full))
print(f"coasting after the action drops to 0: {1000 * full[5:].sum():.1f} mm")
