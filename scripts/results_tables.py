#!/usr/bin/env python3
"""Markdown tables of docs/results.md from a `ndrisk roc --folds K` output (standard library only).

    python3 scripts/results_tables.py ROC_DIR

Reads ROC_DIR/roc_summary.json and prints: counts and clusters; where every curve ends (support) in and out of
sample; the primary comparison (TPR of TTC, THW and TM at the FPR of the calibrated algorithm's RL >= 1, out of
sample first); the warning lead times at that FPR; the support tests and bands; the negative strata; the verdicts.
Nothing is computed here that the summary does not hold, except formatting: a number the summary leaves out
(beyond a curve's support, untestable with few clusters) is printed as "n/a" or "not testable".
"""
import json
import sys


def f3(x):
    return "n/a" if x is None else f"{x:.3f}"


def p_txt(p):
    return "n/a" if p is None else ("< 0.001" if p < 0.001 else f"{p:.3f}")


def ci_txt(c):
    return "n/a" if not c else f"[{c['lo']:.3f}, {c['hi']:.3f}]"


def primary_tables(name, pc):
    if not pc:
        print(f"primary comparison ({name}): none")
        return
    floor = " (the documented floor: the algorithm's FPR is below it)" if pc.get("floor_used") else ""
    print(
        f"Primary comparison, {name}: RL >= 1 at FPR {pc['algorithm_fpr']:.3f}, TPR {pc['algorithm_tpr']:.3f} "
        f"{ci_txt(pc.get('algorithm_tpr_ci'))}; comparators matched at FPR {pc['matched_fpr']:.3f}{floor}; "
        f"{pc['clusters']} clusters, {'testable' if pc.get('testable') else 'not testable'}."
    )
    print()
    print("| detector | threshold | FPR | TPR [95 % CI] | RL>=1 − detector [95 % CI] | p |")
    print("|---|---|---|---|---|---|")
    for r in pc["rows"]:
        diff = "n/a" if r.get("diff") is None else f"{r['diff']:.3f} {ci_txt(r.get('diff_ci'))}"
        p = p_txt(r.get("p")) if pc.get("testable") else "not testable"
        print(f"| {r['detector']} | {f3(r.get('threshold'))} | {f3(r.get('fpr'))} | {f3(r.get('tpr'))} "
              f"{ci_txt(r.get('tpr_ci'))} | {diff} | {p} |")
    print()


def lead_rows(label, lt):
    if not lt:
        return f"| {label} | 0 | n/a | n/a | n/a | n/a | n/a |"
    return (f"| {label} | {lt['n']} | {f3(lt.get('p5'))} | {f3(lt.get('median'))} | {lt.get('at_window_start', 0)} | "
            f"{f3(lt.get('tpr_lead_1s'))} | {f3(lt.get('tpr_lead_2s'))} |")


def main(d):
    j = json.load(open(f"{d}/roc_summary.json"))
    c = j["counts"]
    oos = j.get("out_of_sample")
    print(f"counts: {json.dumps(c)}")
    print(f"clusters: {j['delong']['clusters']} ({j['delong']['cluster_by']}); min_lead_s = {j.get('min_lead_s')}")
    if oos:
        cal = ", ".join(f"{f['intercept_p5']:.3f}/{f['tm_pr1']:.3f}" for f in oos["fold_calibrations"])
        print(f"out of sample: {oos['folds']} folds, fold calibrations c5/tm_pr1: {cal}")
    print()

    # Where each curve ends.
    out = {x["detector"]: x for x in (oos["detectors"] if oos else [])}
    fprs = [t["fpr"] for t in j["detectors"][0].get("tpr_at_fpr", [])]
    head = " | ".join(f"TPR at {x:g} out" for x in fprs)
    print(f"| detector | curve ends at FPR (in / out) | TPR there (in / out) | {head} | mean TPR over support out |")
    print("|---|---|---|" + "---|" * len(fprs) + "---|")
    for x in j["detectors"]:
        o = out.get(x["detector"], x)
        ats = " | ".join(f3(t.get("tpr")) for t in o.get("tpr_at_fpr", []))
        print(f"| {x['detector']} | {x['support']['fpr_max']:.3f} / {o['support']['fpr_max']:.3f} | "
              f"{x['support']['tpr_at_fpr_max']:.3f} / {o['support']['tpr_at_fpr_max']:.3f} | {ats} | "
              f"{f3(o.get('support_mean_tpr'))} |")
    print()

    if oos:
        primary_tables("out of sample", oos["delong"].get("primary"))
    primary_tables("in sample", j["delong"].get("primary"))

    # Lead time at the matched FPR.
    src = oos or j
    pc = src["delong"].get("primary") or {}
    ops = {x["name"]: x for x in src["operating_points"]}
    print(f"Warning lead time at the matched FPR ({'out of sample' if oos else 'in sample'}; s before the onset; "
          "'at start' = alarm already on at the window's start):")
    print()
    print("| detector | detected | p5 | median | at start | TPR lead >= 1 s | TPR lead >= 2 s |")
    print("|---|---|---|---|---|---|---|")
    if "rl>=1" in ops:
        print(lead_rows("RL >= 1", ops["rl>=1"].get("lead_time")))
    for r in pc.get("rows", []):
        print(lead_rows(r["detector"], r.get("lead_time")))
    print()

    print("Support tests and bands (" + ("out of sample" if oos else "in sample") + "):")
    for t in src["delong"].get("support_tests", []):
        print(f"- {t['verdict']}")
    for b in src["delong"].get("bands", []):
        print(f"- band {b['a']} vs {b['b']}: {b['verdict']}")
    print()

    st = j.get("strata")
    if st:
        print(f"Negative strata (offset seed {st.get('offset_seed')}; moderate band {st.get('moderate_band_g')} g):")
        print()
        print("| stratum | evidence | negatives | short | clusters | RL>=1 FPR | RL>=1 TPR | ttc TPR | thw TPR | tm TPR |")
        print("|---|---|---|---|---|---|---|---|---|---|")
        for s in st["strata"]:
            p = s.get("primary") or {}
            rows = {r["detector"]: r for r in p.get("rows", [])}
            t = lambda k: f3(rows.get(k, {}).get("tpr"))
            print(f"| {s['stratum']} | {s['evidence']} | {s['negatives']} | {s['negatives_short_exposure']} | "
                  f"{s['clusters']} | {f3(p.get('algorithm_fpr'))} | {f3(p.get('algorithm_tpr'))} | {t('ttc')} | "
                  f"{t('thw')} | {t('tm')} |")
        print()
        for s in st["strata"]:
            print(f"- {s['stratum']}: {s['verdict']}")
        print()
        print(f"Strata verdict: {st['verdict']}")
        print()
    print(f"Verdict: {j['verdict']}")


if __name__ == "__main__":
    main(sys.argv[1])
