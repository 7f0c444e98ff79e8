#!/usr/bin/env python3
"""What a user would run instead of `ndrisk calibrate --by driver`: statsmodels' MixedLM (REML) of 1/TTC and TM
at onset on speed with a random intercept per driver, on the onsets.csv of an event folder, timed.

    python3 scripts/bench_mixedlm.py DIR [REPEATS]      (pip-installs statsmodels and pandas when missing)

Prints per measure the fit (a, b, tau, sigma) and the best wall time of REPEATS fits (the fit only, without the
LR test, intervals or per-driver thresholds ndrisk adds); docs/performance.md "Per-driver calibration" quotes it.
"""
import subprocess
import sys
import time

try:
    import pandas as pd
    import statsmodels.formula.api as smf
except ImportError:
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "statsmodels", "pandas"], check=True)
    import pandas as pd
    import statsmodels.formula.api as smf


def main(argv):
    if len(argv) < 2:
        print(__doc__)
        return 2
    repeats = int(argv[2]) if len(argv) > 2 else 3
    df = pd.read_csv(f"{argv[1]}/onsets.csv")
    df = df[df["label"] == "dangerous"].dropna(subset=["driver"])
    print(f"{len(df)} onsets of {df['driver'].nunique()} drivers")
    for y in ("ittc", "tm"):
        best = float("inf")
        for _ in range(repeats):
            t0 = time.perf_counter()
            fit = smf.mixedlm(f"{y} ~ v_host", df, groups=df["driver"]).fit(reml=True)
            best = min(best, time.perf_counter() - t0)
        tau = float(fit.cov_re.iloc[0, 0]) ** 0.5
        print(f"{y}: a = {fit.params['Intercept']:.4f}, b = {fit.params['v_host']:.5f}, tau = {tau:.4f}, "
              f"sigma = {fit.scale ** 0.5:.4f}; best of {repeats}: {best:.3f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
