#!/usr/bin/env python3
"""Markdown tables of docs/results.md from a `ndrisk roc --folds K` output (standard library only).

    python3 scripts/results_tables.py ROC_DIR

Reads ROC_DIR/roc_summary.json and prints: counts, the AUC table (in sample / out of sample, 95 % cluster-bootstrap
CI, partial AUC), the operating points, the paired DeLong tests (clustered p in and out of sample, plain p and
bootstrap CI out of sample), the containment bands, the negative strata and the verdict. Nothing is computed here that the summary does
not hold, except formatting.
"""
import json
import sys


def p_txt(p):
    return "< 0.001" if p is not None and p < 0.001 else ("n/a" if p is None else f"{p:.3f}")


def main(d):
    j = json.load(open(f"{d}/roc_summary.json"))
    c = j["counts"]
    print(f"counts: {json.dumps(c)}")
    print(f"clusters: {j['delong']['clusters']} ({j['delong']['cluster_by']})")
    oos = j.get("out_of_sample")
    if oos:
        cal = ", ".join(f"{f['intercept_p5']:.3f}/{f['tm_pr1']:.3f}" for f in oos["fold_calibrations"])
        print(f"fold calibrations c5/tm_pr1: {cal}")
    print()
    print("| detector | AUC in sample | AUC out of sample | pAUC in | pAUC out |")
    print("|---|---|---|---|---|")
    out = {x["detector"]: x for x in (oos["detectors"] if oos else [])}
    for x in j["detectors"]:
        o = out.get(x["detector"], x)
        f = lambda y: f"{y['auc']:.3f} [{y['auc_ci']['lo']:.3f}, {y['auc_ci']['hi']:.3f}]"
        print(f"| {x['detector']} | {f(x)} | {f(o)} | {x['partial_auc']:.3f} | {o['partial_auc']:.3f} |")
    print()
    ops_o = {x["name"]: x for x in (oos["operating_points"] if oos else [])}
    print(" · ".join(
        f"{x['name']}: TPR {x['tpr']:.3f} / FPR {x['fpr']:.3f} in sample, TPR {ops_o.get(x['name'], x)['tpr']:.3f} / "
        f"FPR {ops_o.get(x['name'], x)['fpr']:.3f} out of sample"
        for x in j["operating_points"]
    ))
    print()
    print("| a | b | a − b in | clustered p in | a − b out | plain p out | clustered p out | bootstrap CI out |")
    print("|---|---|---|---|---|---|---|---|")
    cmp_o = {(x["a"], x["b"]): x for x in (oos["delong"]["comparisons"] if oos else [])}
    for x in j["delong"]["comparisons"]:
        o = cmp_o.get((x["a"], x["b"]), x)
        bci = o.get("bootstrap_ci95") or {}
        bci_t = f"[{bci.get('lo', float('nan')):.3f}, {bci.get('hi', float('nan')):.3f}]" if bci else "n/a"
        print(
            f"| {x['a']} | {x['b']} | {x['diff']:.3f} | {p_txt(x['clustered'].get('p'))} | {o['diff']:.3f} | "
            f"{p_txt(o.get('p'))} | {p_txt(o['clustered'].get('p'))} | {bci_t} |"
        )
    print()
    bands_o = {(x["a"], x["b"]): x for x in (oos["delong"].get("bands", []) if oos else [])}

    def up_to(b):
        last = None
        for f, lo in zip(b["fpr"], b["lower"]):
            if lo < 0:
                break
            last = f
        return "—" if last is None else f"{last:g}"

    print("| band | below 0 in | ≥ 0 up to FPR (in) | below 0 out | ≥ 0 up to FPR (out) | critical c (out) |")
    print("|---|---|---|---|---|---|")
    for b in j["delong"]["bands"]:
        o = bands_o.get((b["a"], b["b"]), b)
        n = len(b["fpr"])
        print(
            f"| {b['a']} vs {b['b']} | {len(b['lower_below_zero_at'])} of {n} | {up_to(b)} | "
            f"{len(o['lower_below_zero_at'])} of {n} | {up_to(o)} | {o['critical']:.2f} |"
        )
        print(f"  in: {b['verdict']}")
        print(f"  out: {o['verdict']}")
    print()
    st = j.get("strata")
    if st:
        print(f"negatives in strata (calm-following offsets seeded with {st['offset_seed']}; moderate braking "
              f"{st['moderate_band_g'][0]:g}–{st['moderate_band_g'][1]:g} g):")
        print()
        print("| stratum | negatives | short | numbers | matched FPR | TPR RL ≥ 1 | TPR ttc | TPR thw | TPR tm "
              "| RL ≥ 1 − ttc [CI] | p | claim |")
        print("|---|---|---|---|---|---|---|---|---|---|---|---|")
        for x in st["strata"]:
            p = x.get("primary")
            if not p:
                print(f"| {x['stratum']} | 0 | {x['negatives_short_exposure']} | {x['evidence']} |"
                      + " — |" * 7 + " not evaluable |")
                continue
            rows = {r["detector"]: r for r in p["rows"]}
            t = rows.get("ttc", {})
            ci = t.get("diff_ci") or {}
            ci_t = f" [{ci['lo']:.3f}, {ci['hi']:.3f}]" if ci else ""
            claim = x["verdict"].split("): ", 1)[-1].split(" over the support")[0].split(":")[0]
            print(
                f"| {x['stratum']} | {x['negatives']} | {x['negatives_short_exposure']} | {x['evidence']} | "
                f"{p['matched_fpr']:.3f} | {p['algorithm_tpr']:.3f} | "
                + " | ".join(f"{rows[d]['tpr']:.3f}" if d in rows else "—" for d in ("ttc", "thw", "tm"))
                + f" | {t.get('diff', float('nan')):.3f}{ci_t} | {p_txt(t.get('p'))} | {claim} |"
            )
        print()
        print("strata:", st["verdict"])
        print()
    print("verdict:", j["verdict"])


if __name__ == "__main__":
    main(sys.argv[1])
