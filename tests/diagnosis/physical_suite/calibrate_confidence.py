#!/usr/bin/env python3
"""Fits the coefficients of the diagnosis' confidence (solvers/diagnosis/verdict.cc, Confidence)
on a scored physical-suite run: a logistic regression per verdict status of "the verdict is
right" (the scorer's rule) on the verdict's evidence. Run it on the tuning seed only; the frozen
seed reports how well the coefficients carry over.

    calibrate_confidence.py SUITE_DIR        (SUITE_DIR as written by run_suite.sh)

Standard library only. Prints the coefficients and the reliability table of the current and
the refitted confidence on the same run (in-sample: optimistic by construction)."""
import collections
import json
import math
import sys


def load(suite_dir):
    rows = []
    for case in json.load(open(suite_dir + "/labels.json"))["cases"]:
        stem = case["file"].split("/")[-1].replace(".request.json", "")
        try:
            result = json.load(open("%s/results/%s.result.json" % (suite_dir, stem)))
        except OSError:
            continue
        v = result["verdict"]
        claimed = sorted(e["effect"] for e in v["effects"])
        truth = sorted(e["effect"] for e in case["effects"])
        label = case["label"]
        if label == "none":
            right = v["status"] == "none" and not claimed
        elif label == "not_explainable":
            right = v["status"] in ("partial", "unexplained")
        else:
            right = v["status"] == "explained" and claimed == truth
        evidence = {k: (x if x is not None else 0.0) for k, x in v["evidence"].items()}
        rows.append(dict(status=v["status"], right=right, effects=len(claimed),
                         confidence=v["confidence"], **evidence))
    return rows


def group(status):
    return "partial_or_unexplained" if status in ("partial", "unexplained") else status


def features(r):
    """Must match Confidence() in solvers/diagnosis/verdict.cc."""
    g = group(r["status"])
    if g == "none":
        return [1.0, math.log1p(r["gap_peak_sigma"])]
    if g == "explained":
        return [1.0, math.log(max(r["accept_ratio"], 1e-3)), math.log1p(r["refused_ratio"]),
                float(r["effects"]), math.log1p(r["residual_peak_sigma"])]
    if g == "partial_or_unexplained":
        return [1.0, math.log1p(r["residual_peak_sigma"]), math.log1p(r["gap_peak_sigma"]),
                1.0 if r["status"] == "unexplained" else 0.0]
    return [1.0]


def logistic(z):
    return 1.0 / (1.0 + math.exp(-max(-30.0, min(30.0, z))))


def fit(x, y, ridge=0.1, iterations=60):
    """Newton's method on the ridge-penalised log-likelihood (the ridge keeps small groups
    from extreme coefficients)."""
    n = len(x[0])
    w = [0.0] * n
    for _ in range(iterations):
        g = [ridge * wi for wi in w]
        h = [[ridge if i == j else 0.0 for j in range(n)] for i in range(n)]
        for xi, yi in zip(x, y):
            p = logistic(sum(a * b for a, b in zip(w, xi)))
            for i in range(n):
                g[i] += (p - yi) * xi[i]
                for j in range(n):
                    h[i][j] += p * (1 - p) * xi[i] * xi[j]
        a = [h[i][:] + [g[i]] for i in range(n)]
        for i in range(n):
            pivot = max(range(i, n), key=lambda r: abs(a[r][i]))
            a[i], a[pivot] = a[pivot], a[i]
            for r in range(n):
                if r != i:
                    f = a[r][i] / a[i][i]
                    for c in range(i, n + 1):
                        a[r][c] -= f * a[i][c]
        w = [wi - a[i][n] / a[i][i] for i, wi in enumerate(w)]
    return w


def reliability(pairs, title):
    bins = collections.defaultdict(list)
    for p, right in pairs:
        bins[min(int(p * 10), 9)].append((p, right))
    ece = 0.0
    print(title)
    for b in sorted(bins):
        v = bins[b]
        predicted = sum(p for p, _ in v) / len(v)
        observed = sum(r for _, r in v) / len(v)
        ece += len(v) / len(pairs) * abs(predicted - observed)
        print("  [%.1f, %.1f)  n=%3d  predicted %.3f  observed %.3f" % (b / 10, (b + 1) / 10, len(v), predicted, observed))
    print("  expected calibration error %.3f" % ece)


def main():
    rows = load(sys.argv[1])
    by_group = collections.defaultdict(list)
    for r in rows:
        by_group[group(r["status"])].append(r)
    weights = {}
    for g, rs in sorted(by_group.items()):
        weights[g] = fit([features(r) for r in rs], [1.0 if r["right"] else 0.0 for r in rs])
        print("%-24s n=%3d right=%3d  coefficients %s" % (g, len(rs), sum(r["right"] for r in rs),
              ", ".join("%.4f" % w for w in weights[g])))
    reliability([(r["confidence"], r["right"]) for r in rows], "confidence in the results:")
    reliability([(logistic(sum(a * b for a, b in zip(weights[group(r["status"])], features(r)))),
                  r["right"]) for r in rows], "refitted (in-sample):")


if __name__ == "__main__":
    main()
