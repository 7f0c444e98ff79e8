#!/usr/bin/env python3
"""Independent reference values for ndrisk::roc::delong (run once by hand; tests never call Python).

    python3 scripts/delong_reference.py > fixtures/stats/delong_reference.json

Versions used for the committed file: numpy 2.4.6, scipy 1.17.1 (Python 3).

Method: the fast DeLong algorithm of Sun & Xu (2014), "Fast Implementation of DeLong's Algorithm for Comparing
the Areas Under Correlated Receiver Operating Characteristic Curves", IEEE Signal Processing Letters 21(11),
1389-1393, which obtains DeLong, DeLong & Clarke-Pearson's (1988) structural components from midranks
(ties get the average rank, i.e. count 1/2) instead of the pairwise comparisons the Rust code counts. The
covariance of the two AUCs is S = S10/m + S01/n with S10, S01 the sample covariance matrices (numpy.cov,
divisor m - 1 resp. n - 1) of the components over the m positives and n negatives.
z = (AUC_a - AUC_b) / sqrt(S_aa + S_bb - 2 S_ab); p = 2 * scipy.stats.norm.sf(|z|);
95 % CI = diff -/+ scipy.stats.norm.ppf(0.975) * se.

Convention: a higher score means "more likely positive" (dangerous); AUC = P(score_pos > score_neg) + 1/2 P(tie).
"""
import json

import numpy as np
import scipy
import scipy.stats


def midrank(x):
    """1-based midranks of x (ties get the mean of their ranks), Sun & Xu 2014, Algorithm 1."""
    j = np.argsort(x, kind="mergesort")
    z = x[j]
    n = len(x)
    t = np.zeros(n, dtype=float)
    i = 0
    while i < n:
        k = i
        while k < n and z[k] == z[i]:
            k += 1
        t[i:k] = 0.5 * (i + k - 1) + 1.0
        i = k
    out = np.empty(n, dtype=float)
    out[j] = t
    return out


def fast_delong(pos, neg):
    """pos: (k, m) scores of the positives, neg: (k, n) of the negatives, for k detectors."""
    k, m = pos.shape
    n = neg.shape[1]
    tx = np.array([midrank(pos[r]) for r in range(k)])
    ty = np.array([midrank(neg[r]) for r in range(k)])
    tz = np.array([midrank(np.concatenate([pos[r], neg[r]])) for r in range(k)])
    aucs = tz[:, :m].sum(axis=1) / m / n - (m + 1.0) / 2.0 / n
    v10 = (tz[:, :m] - tx) / n  # per positive: share of negatives below it (+1/2 ties)
    v01 = 1.0 - (tz[:, m:] - ty) / m  # per negative: share of positives above it (+1/2 ties)
    s10 = np.cov(v10)
    s01 = np.cov(v01)
    return aucs, s10 / m + s01 / n


def case(name, a_pos, a_neg, b_pos, b_neg):
    a_pos, a_neg, b_pos, b_neg = (np.asarray(v, dtype=float) for v in (a_pos, a_neg, b_pos, b_neg))
    aucs, s = fast_delong(np.vstack([a_pos, b_pos]), np.vstack([a_neg, b_neg]))
    diff = aucs[0] - aucs[1]
    var = s[0, 0] + s[1, 1] - 2.0 * s[0, 1]
    se = float(np.sqrt(var))
    z = diff / se
    q = scipy.stats.norm.ppf(0.975)
    return {
        "name": name,
        "a_pos": a_pos.tolist(),
        "a_neg": a_neg.tolist(),
        "b_pos": b_pos.tolist(),
        "b_neg": b_neg.tolist(),
        "m": int(len(a_pos)),
        "n": int(len(a_neg)),
        "auc_a": float(aucs[0]),
        "auc_b": float(aucs[1]),
        "var_a": float(s[0, 0]),
        "var_b": float(s[1, 1]),
        "cov_ab": float(s[0, 1]),
        "diff": float(diff),
        "var_diff": float(var),
        "se": se,
        "z": float(z),
        "p": float(2.0 * scipy.stats.norm.sf(abs(z))),
        "ci95": [float(diff - q * se), float(diff + q * se)],
    }


rng = np.random.default_rng(20261215)
cases = []

# 1. Continuous, correlated scores, no ties (a latent danger read by two noisy detectors).
m, n = 30, 45
lat_p, lat_n = rng.normal(1.0, 1.0, m), rng.normal(0.0, 1.0, n)
cases.append(
    case(
        "continuous_m30_n45",
        lat_p + rng.normal(0, 0.5, m),
        lat_n + rng.normal(0, 0.5, n),
        lat_p + rng.normal(0, 1.2, m),
        lat_n + rng.normal(0, 1.2, n),
    )
)

# 2. The same kind of data rounded to integers: many ties within and between the groups.
m, n = 40, 60
lat_p, lat_n = rng.normal(1.0, 1.0, m), rng.normal(0.0, 1.0, n)
cases.append(
    case(
        "integer_ties_m40_n60",
        np.round(2 * (lat_p + rng.normal(0, 0.6, m))),
        np.round(2 * (lat_n + rng.normal(0, 0.6, n))),
        np.round(lat_p + rng.normal(0, 1.0, m)),
        np.round(lat_n + rng.normal(0, 1.0, n)),
    )
)

# 3. Like ndrisk's sweep scores: minus the first firing index on a 0..K grid, K = "never fires" (a big tied
#    block at the bottom), b a threshold detector with a few exact ties.
m, n, K = 25, 80, 20
a_pos = -np.minimum(rng.integers(0, 12, m), K).astype(float)
a_neg = -np.where(rng.random(n) < 0.6, K, rng.integers(5, K, n)).astype(float)
b_pos = -np.round(rng.uniform(0.5, 4.0, m), 1)
b_neg = -np.round(rng.uniform(1.0, 8.0, n), 1)
cases.append(case("sweep_index_with_never_m25_n80", a_pos, a_neg, b_pos, b_neg))

# 4. Small, hand-made, ties everywhere, a worse than b.
cases.append(
    case(
        "small_hand_ties_m5_n7",
        [1, 2, 2, 3, 3],
        [1, 1, 2, 2, 3, 0, 2],
        [3, 3, 2, 4, 4],
        [1, 2, 0, 0, 3, 1, 2],
    )
)

# 5. Minimal group sizes (m = n = 2).
cases.append(case("minimal_m2_n2", [0.9, 0.4], [0.5, 0.1], [0.7, 0.3], [0.7, 0.2]))

# 6. A clear difference (small p): a reads the latent danger almost exactly, b barely.
m, n = 60, 90
lat_p, lat_n = rng.normal(1.2, 1.0, m), rng.normal(0.0, 1.0, n)
cases.append(
    case(
        "significant_m60_n90",
        lat_p + rng.normal(0, 0.2, m),
        lat_n + rng.normal(0, 0.2, n),
        lat_p + rng.normal(0, 3.0, m),
        lat_n + rng.normal(0, 3.0, n),
    )
)

out = {
    "generator": "scripts/delong_reference.py",
    "numpy": np.__version__,
    "scipy": scipy.__version__,
    "method": "fast DeLong (Sun & Xu 2014) by midranks; higher score = positive",
    "cases": cases,
}
print(json.dumps(out, indent=1))
