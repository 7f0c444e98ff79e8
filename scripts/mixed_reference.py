#!/usr/bin/env python3
"""Independent reference of ndrisk::stats::mixed (the random-intercept REML fit), run by hand; tests never call Python.

    python3 scripts/mixed_reference.py    # writes fixtures/stats/mixed_onsets.csv and fixtures/stats/mixed_reference.json

The onsets (driver, v, y) are drawn once with numpy (seed 2026): 14 drivers with 1 to 16 onsets each, speeds
4-25 m/s, y = 1.1 - 0.07 v + u_i + e (u_i ~ N(0, 0.35^2), e ~ N(0, 0.38^2)), rounded to 4 decimals. Two ways:

- "scipy": the REML log-likelihood written with dense matrices, V = s2 (I + lam Z Z'),
  l(lam) = -1/2 [ln|V| + ln|X'V^-1 X| + r'V^-1 r + (N - 2) ln 2 pi] with s2 profiled out, maximised over lam with
  scipy.optimize.minimize_scalar (bounded, xatol 1e-15) inside the bracket of a log grid; BLUPs
  u_i = tau2 1'V_i^-1 r_i; LR test against lam = 0 with p = chi2.sf(LR, 1) / 2; 95 % profile intervals of lam
  (hence ICC) and of tau2 (s2 maximised at each tau2) by scipy.optimize.brentq.
- "statsmodels": MixedLM(y, [1, v], groups).fit(reml=True): fixed effects, their SEs, tau2 = cov_re, s2 = scale,
  BLUPs = random_effects.
"""
import json
import pathlib

import numpy as np
import scipy
import scipy.optimize as so
import scipy.stats as st
import statsmodels
import statsmodels.api as sm

ROOT = pathlib.Path(__file__).resolve().parent.parent
rng = np.random.default_rng(2026)
sizes = [1, 2, 3, 16, 5, 8, 12, 4, 9, 15, 6, 10, 3, 7]
rows = []
for d, n in enumerate(sizes):
    u = rng.normal(0, 0.35)
    for _ in range(n):
        v = round(float(rng.uniform(4, 25)), 3)
        y = round(1.1 - 0.07 * v + u + float(rng.normal(0, 0.38)), 4)
        rows.append((d, v, y))
g = np.array([r[0] for r in rows])
v = np.array([r[1] for r in rows])
y = np.array([r[2] for r in rows])
N = len(y)
X = np.column_stack([np.ones(N), v])
Z = (g[:, None] == np.arange(len(sizes))[None, :]).astype(float)


def parts(lam, s2=None):
    H = np.eye(N) + lam * Z @ Z.T
    Hi = np.linalg.inv(H)
    A = X.T @ Hi @ X
    beta = np.linalg.solve(A, X.T @ Hi @ y)
    r = y - X @ beta
    rss = float(r @ Hi @ r)
    return H, Hi, A, beta, r, rss


def reml(lam, s2=None):
    H, Hi, A, beta, r, rss = parts(lam)
    if s2 is None:
        s2 = rss / (N - 2)
    _, ldh = np.linalg.slogdet(H)
    _, lda = np.linalg.slogdet(A)
    # ln|V| = N ln s2 + ln|H|; ln|X'V^-1X| = ln|A| - 2 ln s2; r'V^-1 r = rss / s2.
    return -0.5 * (N * np.log(s2) + ldh + lda - 2 * np.log(s2) + rss / s2 + (N - 2) * np.log(2 * np.pi))


grid = np.concatenate([[0.0], 10 ** (np.arange(-32, 17) / 4)])
vals = np.array([reml(l) for l in grid])
i = int(np.argmax(vals))
lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
res = so.minimize_scalar(lambda l: -reml(l), bounds=(lo, hi), method="bounded", options={"xatol": 1e-15})
lam = float(res.x) if -res.fun >= vals[i] else float(grid[i])
H, Hi, A, beta, r, rss = parts(lam)
s2 = rss / (N - 2)
tau2 = lam * s2
cov = s2 * np.linalg.inv(A)
best = reml(lam)
null = reml(0.0)
lr = max(2 * (best - null), 0.0)
p = 0.5 * st.chi2.sf(lr, 1) if lr > 0 else 1.0
blups = [float(tau2 * Z[:, d] @ np.linalg.solve(s2 * H, r)) for d in range(len(sizes))]
cond_sd = [float(np.sqrt(tau2 * s2 / (s2 + n * tau2))) for n in sizes]
level = best - st.chi2.ppf(0.95, 1) / 2
f = lambda l: reml(l) - level
lam_lo = 0.0 if f(0.0) >= 0 else so.brentq(f, 0.0, lam, xtol=1e-14, rtol=1e-13)
h = lam * 2 + 1e-3
while f(h) >= 0:
    h *= 4
lam_hi = so.brentq(f, lam, h, xtol=1e-14, rtol=1e-13)


def prof_tau2(t2):
    r2 = so.minimize_scalar(lambda ls: -reml(t2 / np.exp(ls), np.exp(ls)), bounds=(np.log(s2) - 4, np.log(s2) + 4),
                            method="bounded", options={"xatol": 1e-12})
    return -r2.fun


ft = lambda t2: prof_tau2(t2) - level
t_lo = 0.0 if ft(0.0) >= 0 else so.brentq(ft, 0.0, tau2, xtol=1e-14, rtol=1e-12)
h = tau2 * 2 + 1e-3
while ft(h) >= 0:
    h *= 4
t_hi = so.brentq(ft, tau2, h, xtol=1e-14, rtol=1e-12)

md = sm.MixedLM(y, X, groups=g).fit(reml=True)
sm_blups = [float(np.asarray(md.random_effects[d])[0]) for d in range(len(sizes))]

out = {
    "versions": {"numpy": np.__version__, "scipy": scipy.__version__, "statsmodels": statsmodels.__version__},
    "scipy": {
        "a": float(beta[0]), "b": float(beta[1]), "se_a": float(np.sqrt(cov[0, 0])), "se_b": float(np.sqrt(cov[1, 1])),
        "tau": float(np.sqrt(tau2)), "sigma": float(np.sqrt(s2)), "icc": lam / (1 + lam),
        "icc_ci": [lam_lo / (1 + lam_lo), lam_hi / (1 + lam_hi)], "tau_ci": [float(np.sqrt(t_lo)), float(np.sqrt(t_hi))],
        "lrt": float(lr), "lrt_p": float(p), "reml_loglik": float(best), "blups": blups, "cond_sd": cond_sd,
    },
    "statsmodels": {
        "a": float(md.fe_params[0]), "b": float(md.fe_params[1]), "se_a": float(md.bse_fe[0]),
        "se_b": float(md.bse_fe[1]), "tau": float(np.sqrt(np.asarray(md.cov_re)[0, 0])), "sigma": float(np.sqrt(md.scale)),
        "blups": sm_blups,
    },
}
with open(ROOT / "fixtures/stats/mixed_onsets.csv", "w") as fh:
    fh.write("driver,v,y\n")
    for d, vv, yy in rows:
        fh.write(f"{d},{vv},{yy}\n")
(ROOT / "fixtures/stats/mixed_reference.json").write_text(json.dumps(out, indent=1) + "\n")
print(json.dumps(out["scipy"], indent=1))
print(json.dumps(out["statsmodels"], indent=1))
