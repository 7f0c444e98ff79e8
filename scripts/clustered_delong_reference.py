#!/usr/bin/env python3
"""Independent reference values for ndrisk::roc::delong::delong_clustered (run once by hand; tests never call
Python).

    python3 scripts/clustered_delong_reference.py > fixtures/stats/clustered_delong_reference.json

Method: Obuchowski (1997), "Nonparametric analysis of clustered ROC curve data", Biometrics 53, 567-578,
written out literally from the paper's terms (not from the Rust code's per-cluster influence form): the
kernel matrix psi[i, j] = 1, 1/2, 0 (positive i above, tied with, below negative j) from numpy broadcasting;
per cluster k the sums X_k = sum over its positives of psi-row means (V10) and Y_k = sum over its negatives of
psi-column means (V01); with I clusters, M positives, N negatives, m_k, n_k cases per cluster and
theta = AUC:

    S10^{rs} = I / ((I - 1) M) * sum_k (X_k^r - m_k theta^r)(X_k^s - m_k theta^s)
    S01^{rs} = I / ((I - 1) N) * sum_k (Y_k^r - n_k theta^r)(Y_k^s - n_k theta^s)
    S11^{rs} = I / (I - 1)     * sum_k (X_k^r - m_k theta^r)(Y_k^s - n_k theta^s)
    Cov(theta^r, theta^s) = S10^{rs}/M + S01^{rs}/N + (S11^{rs} + S11^{sr})/(M N)

Var(diff) = Cov_aa + Cov_bb - 2 Cov_ab; z = diff / se; p = erfc(|z| / sqrt 2) (math.erfc); 95 % CI =
diff -/+ statistics.NormalDist().inv_cdf(0.975) * se (Python's standard library; scipy is not needed). Clusters are numbered 0..K-1; every cluster in the cases holds at least
one case. Convention as scripts/delong_reference.py: higher score = more likely positive.
"""
import json
import math
import platform
import statistics

import numpy as np


def psi(pos, neg):
    p = pos[:, None]
    q = neg[None, :]
    return (p > q).astype(float) + 0.5 * (p == q)


def clustered(a_pos, a_neg, b_pos, b_neg, c_pos, c_neg):
    c_pos = np.asarray(c_pos, dtype=int)
    c_neg = np.asarray(c_neg, dtype=int)
    clusters = np.unique(np.concatenate([c_pos, c_neg]))
    i_count = len(clusters)
    m, n = len(c_pos), len(c_neg)
    terms = []
    for pos, neg in ((a_pos, a_neg), (b_pos, b_neg)):
        k = psi(pos, neg)
        theta = k.mean()
        v10 = k.mean(axis=1)
        v01 = k.mean(axis=0)
        x = np.array([v10[c_pos == c].sum() - (c_pos == c).sum() * theta for c in clusters])
        y = np.array([v01[c_neg == c].sum() - (c_neg == c).sum() * theta for c in clusters])
        terms.append((theta, x, y))
    f = i_count / (i_count - 1.0)

    def cov(r, s):
        _, xr, yr = terms[r]
        _, xs, ys = terms[s]
        s10 = f / m * np.sum(xr * xs)
        s01 = f / n * np.sum(yr * ys)
        s11_rs = f * np.sum(xr * ys)
        s11_sr = f * np.sum(xs * yr)
        return s10 / m + s01 / n + (s11_rs + s11_sr) / (m * n)

    var_a, var_b, cov_ab = cov(0, 0), cov(1, 1), cov(0, 1)
    return terms[0][0], terms[1][0], var_a, var_b, cov_ab, i_count


def case(name, a_pos, a_neg, b_pos, b_neg, c_pos, c_neg):
    a_pos, a_neg, b_pos, b_neg = (np.asarray(v, dtype=float) for v in (a_pos, a_neg, b_pos, b_neg))
    auc_a, auc_b, var_a, var_b, cov_ab, i_count = clustered(a_pos, a_neg, b_pos, b_neg, c_pos, c_neg)
    diff = auc_a - auc_b
    var = var_a + var_b - 2.0 * cov_ab
    se = float(np.sqrt(var))
    z = diff / se
    q = statistics.NormalDist().inv_cdf(0.975)
    return {
        "name": name,
        "a_pos": a_pos.tolist(),
        "a_neg": a_neg.tolist(),
        "b_pos": b_pos.tolist(),
        "b_neg": b_neg.tolist(),
        "c_pos": [int(c) for c in c_pos],
        "c_neg": [int(c) for c in c_neg],
        "clusters": int(i_count),
        "auc_a": float(auc_a),
        "auc_b": float(auc_b),
        "var_a": float(var_a),
        "var_b": float(var_b),
        "cov_ab": float(cov_ab),
        "diff": float(diff),
        "var_diff": float(var),
        "se": se,
        "z": float(z),
        "p": float(math.erfc(abs(z) / math.sqrt(2.0))),
        "ci95": [float(diff - q * se), float(diff + q * se)],
    }


def main():
    rng = np.random.default_rng(20261222)
    cases = []
    # 1. Continuous scores, 8 clusters with a shared cluster effect, mixed positives and negatives per cluster.
    k, m, n = 8, 30, 40
    c_pos = rng.integers(0, k, m)
    c_neg = rng.integers(0, k, n)
    u = rng.normal(0, 1, k)
    a_pos = u[c_pos] + rng.normal(1.0, 1, m)
    a_neg = u[c_neg] + rng.normal(0.0, 1, n)
    b_pos = 0.5 * u[c_pos] + rng.normal(0.6, 1, m)
    b_neg = 0.5 * u[c_neg] + rng.normal(0.0, 1, n)
    cases.append(case("continuous_cluster_effect", a_pos, a_neg, b_pos, b_neg, c_pos, c_neg))
    # 2. The same rounded to integers: heavy ties within and across clusters.
    cases.append(case("rounded_ties", np.round(a_pos), np.round(a_neg), np.round(b_pos), np.round(b_neg), c_pos, c_neg))
    # 3. Sweep-like index scores (minus the first firing index, 0..-K) with a big "never fires" tie block, and
    #    clusters holding only positives or only negatives.
    c_pos3 = np.array([0, 0, 1, 1, 1, 2, 3, 3, 4, 5, 5, 5])
    c_neg3 = np.array([0, 2, 2, 6, 6, 6, 7, 7, 7, 7, 8, 8, 8, 9])
    ap = -np.array([0, 3, 1, 5, 20, 2, 4, 4, 20, 0, 1, 7], dtype=float)
    an = -np.array([20, 6, 20, 20, 8, 20, 3, 20, 20, 9, 20, 20, 4, 20], dtype=float)
    bp = -np.array([2, 3, 3, 6, 20, 1, 5, 20, 20, 2, 1, 9], dtype=float)
    bn = -np.array([20, 5, 20, 4, 20, 20, 20, 20, 7, 20, 20, 3, 20, 20], dtype=float)
    cases.append(case("index_scores_never_fires_block", ap, an, bp, bn, c_pos3, c_neg3))
    # 4. Small hand-made case with ties, 3 clusters.
    cases.append(
        case(
            "small_hand_ties",
            [3, 2, 2, 5],
            [1, 2, 0],
            [2, 2, 1, 4],
            [1, 1, 2],
            [0, 0, 1, 2],
            [0, 1, 2],
        )
    )
    # 5. Every case its own cluster (I = M + N).
    ap5 = rng.normal(0.5, 1, 10)
    an5 = rng.normal(0, 1, 12)
    bp5 = ap5 + rng.normal(0, 1.0, 10)
    bn5 = an5 + rng.normal(0, 1.0, 12)
    cases.append(case("singleton_clusters", np.round(ap5, 1), np.round(an5, 1), np.round(bp5, 1), np.round(bn5, 1),
                      np.arange(10), np.arange(10, 22)))
    print(json.dumps({"numpy": np.__version__, "python": platform.python_version(), "cases": cases}, indent=1))


if __name__ == "__main__":
    main()
