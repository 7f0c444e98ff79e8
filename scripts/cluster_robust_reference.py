#!/usr/bin/env python3
"""Independent reference values for ndrisk::stats::cluster_robust_slope (run once by hand; tests never call Python).

    python3 scripts/cluster_robust_reference.py > fixtures/stats/cluster_robust_reference.json

statsmodels.api.OLS(y, add_constant(x)).fit(cov_type="cluster", cov_kwds={"groups": g}, use_t=True): the CR1
(Liang-Zeger) sandwich with statsmodels' default small-sample factor G/(G-1)*(N-1)/(N-K), K = 2, and t with
G - 1 degrees of freedom. The naive OLS SE and p (the same model without cov_type) are written beside them.
Cases: onsets clustered by recording with a recording effect (so the robust SE differs from the naive one), few
and many clusters, unequal cluster sizes.
"""
import json
import numpy as np
import scipy
import statsmodels
import statsmodels.api as sm


def case(name, x, y, g):
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    g = np.asarray(g, dtype=int)
    X = sm.add_constant(x)
    naive = sm.OLS(y, X).fit()
    robust = sm.OLS(y, X).fit(cov_type="cluster", cov_kwds={"groups": g}, use_t=True)
    return {
        "name": name,
        "x": x.tolist(),
        "y": y.tolist(),
        "cluster": g.tolist(),
        "clusters": int(len(np.unique(g))),
        "slope": float(robust.params[1]),
        "se_slope_naive": float(naive.bse[1]),
        "p_naive": float(naive.pvalues[1]),
        "se_slope_cr1": float(robust.bse[1]),
        "t_cr1": float(robust.tvalues[1]),
        "df_cr1": float(robust.df_resid_inference),
        "p_cr1": float(robust.pvalues[1]),
    }


def clustered(rng, sizes, slope, tau, sigma, speed_by_cluster):
    xs, ys, gs = [], [], []
    for k, n in enumerate(sizes):
        u = tau * rng.standard_normal()
        centre = rng.uniform(6.0, 20.0)
        for _ in range(n):
            v = centre + rng.normal(0.0, 2.0) if speed_by_cluster else rng.uniform(4.0, 24.0)
            xs.append(v)
            ys.append(1.1 + slope * v + u + sigma * rng.standard_normal())
            gs.append(k)
    return xs, ys, gs


rng = np.random.default_rng(20261225)
cases = []
for name, sizes, slope, tau, by in [
    ("two_recordings_21_onsets", [10, 11], -0.05, 0.15, True),
    ("three_recordings_unequal", [4, 9, 15], -0.03, 0.2, True),
    ("five_recordings", [6, 8, 5, 9, 7], -0.02, 0.25, True),
    ("twelve_recordings_no_effect", [3, 5, 4, 6, 2, 7, 5, 4, 3, 6, 5, 4], 0.0, 0.2, False),
    ("forty_recordings", [int(n) for n in rng.integers(1, 12, size=40)], -0.07, 0.2, True),
]:
    x, y, g = clustered(rng, sizes, slope, tau, 0.38, by)
    cases.append(case(name, x, y, g))

print(json.dumps({
    "generator": "scripts/cluster_robust_reference.py",
    "versions": {"numpy": np.__version__, "scipy": scipy.__version__, "statsmodels": statsmodels.__version__},
    "cases": cases,
}, indent=1))
