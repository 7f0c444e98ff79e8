#!/usr/bin/env python3
"""Independent reference values for ndrisk::stats (run once by hand; tests never call Python).

    python3 scripts/stats_reference.py > fixtures/stats/reference.json

Versions used for the committed file: numpy 2.4.6, scipy 1.17.1, statsmodels 0.15.0 (Python 3).
OLS, t, p, R^2: statsmodels.api.OLS(y, add_constant(x)).fit(); Durbin-Watson:
statsmodels.stats.stattools.durbin_watson(resid); quantiles: numpy.quantile(x, p) (method="linear",
Hyndman-Fan type 7); AUC: numpy.trapezoid over the ROC points sorted by (fpr, tpr) with (0,0) and (1,1)
added, and scipy.stats.mannwhitneyu for the AUC of a "score <= theta" detector.
"""
import json
import numpy as np
import scipy
import scipy.stats
import statsmodels
import statsmodels.api as sm
from statsmodels.stats.stattools import durbin_watson


def ols_case(name, x, y):
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    res = sm.OLS(y, sm.add_constant(x)).fit()
    return {
        "name": name,
        "x": x.tolist(),
        "y": y.tolist(),
        "intercept": float(res.params[0]),
        "slope": float(res.params[1]),
        "se_intercept": float(res.bse[0]),
        "se_slope": float(res.bse[1]),
        "t": float(res.tvalues[1]),
        "p": float(res.pvalues[1]),
        "r2": float(res.rsquared),
        "durbin_watson": float(durbin_watson(res.resid)),
    }


rng = np.random.default_rng(20261213)
v = rng.uniform(4.0, 25.0, 75)
ittc = -0.0717 * v + 1.18 + rng.normal(0.0, 0.35, 75)
tm = 0.5 - 0.005 * v + rng.normal(0.0, 0.45, 75)
v2 = rng.uniform(2.0, 30.0, 400)
y2 = 0.3 * v2 - 2.0 + rng.standard_t(4, 400)

ols = [
    ols_case("paper_like_ittc_n75", v, ittc),
    ols_case("flat_tm_n75", v, tm),
    ols_case("heavy_tail_n400", v2, y2),
    ols_case("small_n5", [1, 2, 3, 4, 5], [2.1, 3.9, 6.2, 7.8, 10.1]),
    ols_case("minimal_n3", [0, 1, 3], [1, 0, 2]),
]

probs = [0.0, 0.05, 0.25, 0.333, 0.5, 0.95, 1.0]
qvecs = {
    "single": [3.0],
    "pair": [2.0, 1.0],
    "five_unsorted": [5.0, 1.0, 4.0, 2.0, 3.0],
    "ties": [1.0, 1.0, 2.0, 2.0, 2.0, 3.0, 10.0],
    "normal_n75": rng.normal(0.5, 0.45, 75).tolist(),
}
quantiles = [
    {"name": k, "x": xs, "p": probs, "q": [float(q) for q in np.quantile(np.asarray(xs), probs)]}
    for k, xs in qvecs.items()
]


def trapezoid_auc(points):
    pts = sorted(set([(0.0, 0.0), (1.0, 1.0)] + [tuple(p) for p in points]))
    f = np.array([p[0] for p in pts])
    t = np.array([p[1] for p in pts])
    return float(np.trapezoid(t, f))


auc_points = [
    {"name": "diagonal", "points": [[0.5, 0.5]]},
    {"name": "convex", "points": [[0.1, 0.6], [0.3, 0.85], [0.6, 0.95]]},
    {"name": "unsorted_dupes", "points": [[0.6, 0.95], [0.1, 0.6], [0.1, 0.6], [0.3, 0.85], [0.0, 0.2]]},
]
for c in auc_points:
    c["auc"] = trapezoid_auc(c["points"])

# Score detectors (alarm when score <= theta): dangerous scores lower. AUC = P(s_d < s_n) + P(tie)/2.
sd = np.round(rng.gamma(2.0, 1.0, 60), 1)
sn = np.round(rng.gamma(4.0, 1.0, 90), 1)
u = scipy.stats.mannwhitneyu(sn, sd, alternative="two-sided").statistic
score_auc = {"name": "gamma_rounded_ties", "dangerous": sd.tolist(), "normal": sn.tolist(),
             "auc": float(u / (len(sd) * len(sn)))}

print(json.dumps({
    "generator": "scripts/stats_reference.py",
    "versions": {"numpy": np.__version__, "scipy": scipy.__version__, "statsmodels": statsmodels.__version__},
    "ols": ols,
    "quantiles": quantiles,
    "auc_points": auc_points,
    "score_auc": [score_auc],
}, indent=1))
