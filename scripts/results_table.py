#!/usr/bin/env python3
"""Writes doc/results.md from the summary.json files of scripts/results.sh."""
import csv
import json
import os
import platform
import subprocess
import sys


def fmt(v, digits=3):
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.{digits}f}"
    return str(v)


def opencv_version():
    try:
        return subprocess.run(["pkg-config", "--modversion", "opencv4"], capture_output=True, text=True).stdout.strip()
    except OSError:
        return "?"


def consistent_of(row):
    """The pair's ground-truth-consistent matches (pairs.csv column `consistent`), or None."""
    v = row.get("consistent")
    return None if v in (None, "", "null") else int(v)


def pair_table(rows, methods):
    """Per pair of a plane set: correct / inliers and H error of every method."""
    if not rows or any(r["kind"] != "H" for r in rows):
        return []
    pairs = {}
    for r in rows:
        name = os.path.splitext(os.path.basename(r["image1"]))[0]
        pairs.setdefault(name, {})[r["method"]] = r
    lines = ["Per pair: correct / inliers (median H error px); consistent: the pair's matches that agree with "
             "the ground truth (3 px), the most correct inliers a method can have.", "",
             "| pair | consistent | " + " | ".join(methods) + " |", "|---|---|" + "---|" * len(methods)]
    for name, by in pairs.items():
        consistent = consistent_of(next(iter(by.values())))
        cells = [fmt(consistent)]
        for m in methods:
            r = by.get(m)
            if r is None or r["success"] != "1":
                cells.append("-")
            else:
                err = "-" if r["h_error"] in ("", "null") else f"{float(r['h_error']):.2f}"
                cells.append(f"{r['correct']} / {r['inliers']} ({err})")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return lines + [""]


def hard_negatives(path, methods, n_positive):
    """What bounds tpr_at_fpr0: per method, the most confident negative and wrong label, and the
    TPR above the most confident negative alone (what every wrong label removed would reach)."""
    rows = list(csv.DictReader(open(path))) if os.path.exists(path) else []
    if not rows or not n_positive:
        return []
    lines = ["What bounds tpr_at_fpr0: the most confident negative image and the most confident wrong label "
             "(score, inliers), and the TPR that the threshold just above the negative alone would give.", "",
             "| method | top negative | top wrong label | TPR above the top negative |", "|---|---|---|---|"]
    for m in methods:
        det = [r for r in rows if r["method"] == m and r["detected_label"]]
        neg = [r for r in det if not r["label"]]
        wrong = [r for r in det if r["label"] and r["label"] != r["detected_label"]]
        if not neg and not wrong:
            continue
        top = max(neg, key=lambda r: float(r["score"])) if neg else None
        bad = max(wrong, key=lambda r: float(r["score"])) if wrong else None
        thr = float(top["score"]) if top else float("-inf")
        above = sum(1 for r in det if r["label"] == r["detected_label"] and float(r["score"]) > thr)
        cell = lambda r, t: "-" if r is None else f"{float(r['score']):.1f} ({r['inliers']}): {t}"
        lines.append(f"| {m} | {cell(top, '-> ' + top['detected_label'] if top else '')} | "
                     f"{cell(bad, (bad['label'] + ' -> ' + bad['detected_label']) if bad else '')} | "
                     f"{above / n_positive:.3f} |")
    return lines + [""]


def best_tpr_within(path, methods, fpr_limit):
    """Per method, the largest TPR (right labels) that any threshold gives at FPR <= fpr_limit (roc.csv)."""
    rows = list(csv.DictReader(open(path))) if os.path.exists(path) else []
    best = {}
    for r in rows:
        if float(r["fpr"]) <= fpr_limit + 1e-12:
            best[r["method"]] = max(best.get(r["method"], 0.0), float(r["tpr"]))
    return [f"{m} {best.get(m, 0.0):.3f}" for m in methods]


def quantiles(values):
    """'n: min / median / max' of a list of floats, or '-'."""
    if not values:
        return "-"
    v = sorted(values)
    return f"{len(v)}: {v[0]:.3f} / {v[len(v) // 2]:.3f} / {v[-1]:.3f}"


def eq7_recognition(path):
    """Eq. 7 and relative error of the second planes that combined evaluated, true against false."""
    rows = list(csv.DictReader(open(path))) if os.path.exists(path) else []
    rows = [r for r in rows if r["method"] == "combined" and r.get("eq7_error")]
    if not rows:
        return []
    right = [r for r in rows if r["label"] and r["label"] == r["detected_label"]]
    false = [r for r in rows if r not in right]
    def cells(group):
        passed = sum(1 for r in group if r["two_plane_decision"] == "1")
        return (f"{quantiles([float(r['eq7_error']) for r in group])} | "
                f"{quantiles([float(r['relative_error']) for r in group])} | {passed} |")
    return ["Second planes that combined evaluated for its best detection (n: min / median / max; "
            "consistent: both Eq. 7 <= maxError and relative error <= maxRelativeError):", "",
            "| best detection | Eq. 7 error | relative error | consistent |", "|---|---|---|---|",
            "| right label | " + cells(right), "| negative or wrong label | " + cells(false), ""]


def eq7_geometry(rows):
    """Eq. 7 and relative error of homography3d's evaluated pairs: true pairs in an F set, spurious ones in an H set."""
    rows = [r for r in rows if r["method"] == "homography3d" and r.get("eq7_error") not in (None, "", "null", "nan")]
    if not rows:
        return []
    eq7 = [float(r["eq7_error"]) for r in rows]
    rel = [float(r["relative_error"]) for r in rows if r.get("relative_error") not in (None, "", "null", "nan")]
    planar = all(r["kind"] == "H" for r in rows)
    what = ("planar pairs: no second plane is real" if planar else "true pairs of one rigid scene")
    return [f"homography3d's evaluated second planes ({what}; n: min / median / max): Eq. 7 error {quantiles(eq7)}; "
            f"relative error {quantiles(rel)}.", ""]


def ci(v, key, digits=3):
    """'value [lo, hi]' of a figure of a method's summary (or of its 'held' part), or '-'."""
    x = v.get(key)
    if x is None:
        return "-"
    iv = v.get("ci95", {}).get(key)
    return f"{fmt(x, digits)}" + (f" [{fmt(iv[0], 2)}, {fmt(iv[1], 2)}]" if iv else "")


def robust_tables(s):
    """The figures of every method and of combined's own classifiers: the sweep of their ranking over
    every image, and their threshold calibrated on the other folds (held), with 95% intervals."""
    rows = [(m, v) for m, v in s["methods"].items()] + \
           [(f"combined: {c}", v) for c, v in s.get("combined_classifiers", {}).items()]
    lines = [f"TPR at FPR <= B is the largest TPR with FPR <= B (FPR: negatives with a detection over negatives), "
             f"with the wrong-label rate there (positives with a wrong label over positives); pAUC 0.1 is the mean TPR "
             f"over FPR in [0, 0.1]. [95% bootstrap interval over {s.get('resamples', '?')} resamples of the test "
             "images.] **Held**: each image is decided by a threshold (combined: an operating point) calibrated on "
             "the other folds at cost ratios 1e-3 to 1e4, never on itself; the curve is those decisions. **Sweep**: "
             "the threshold swept over every image, the ranking's best case. `combined: x` rows are the "
             "classifiers of combined's one pass on their own.", "",
             "| method | held: TPR at FPR <= 0.01 | wrong labels there | held: TPR at FPR <= 0.05 | held: pAUC 0.1 "
             "| sweep: TPR at FPR <= 0.01 | sweep: pAUC 0.1 | sweep: TPR at FPR 0 (one image decides) |",
             "|---|---|---|---|---|---|---|---|"]
    for m, v in rows:
        h = v.get("held", {})
        lines.append(f"| {m} | {ci(h, 'tpr_at_fpr_0.01')} | {fmt(h.get('wrong_label_at_fpr_0.01'))} | "
                     f"{ci(h, 'tpr_at_fpr_0.05')} | {ci(h, 'pauc_0.1')} | "
                     f"{ci(v, 'tpr_at_fpr_0.01')} | {ci(v, 'pauc_0.1')} | {fmt(v['tpr_at_fpr0'])} |")
    return lines + [""]


def promises_table(s):
    """What combined's calibration promised on the other folds against what the held folds measured."""
    p = s.get("combined_promises")
    if not p:
        return []
    lines = ["combined's calibration at each cost ratio (C_fp / C_fn): what the other folds promised, and what the "
             "held folds measured [95% interval]. The promise holds when it lies in the interval.", "",
             "| cost ratio | classifier (folds) | FPR promised | FPR measured | TPR promised | TPR measured | "
             "wrong labels measured | holds |", "|---|---|---|---|---|---|---|---|"]
    for e in p:
        iv = lambda k: f" [{fmt(e[k][0], 3)}, {fmt(e[k][1], 3)}]" if k in e else ""
        lines.append(f"| {fmt(e['cost_ratio'], 2)} | {e['classifiers']} | {fmt(e['promised_fpr'])} | "
                     f"{fmt(e['measured_fpr'])}{iv('measured_fpr_ci95')} | {fmt(e['promised_tpr'])} | "
                     f"{fmt(e['measured_tpr'])}{iv('measured_tpr_ci95')} | {fmt(e['measured_wrong_label'])} | "
                     f"{'yes' if e['fpr_holds'] and e['tpr_holds'] else 'no'} |")
    return lines + [""]


def reliability_table(s, name):
    """The calibrated probability on held folds, per bin of predicted probability."""
    r = s.get("combined_reliability")
    if not r:
        return []
    cells = [f"{fmt(b['from'], 1)}: {b['n']}, {fmt(b['predicted'], 2)} / {fmt(b['observed'], 2)}"
             for b in r["bins"] if b["n"]]
    return [f"combined's calibrated probability (Detection::probability, isotonic) on held folds, per bin of "
            f"predicted probability (from: n, mean predicted / share right): " + "; ".join(cells) +
            f". Largest gap over bins of at least 20 detections: {fmt(r['max_gap_bins_of_20'])}.", "",
            f"![Reliability of combined's probability on {name}](images/reliability_{name}.png)", ""]


README_BEGIN = "<!-- results:begin (scripts/results.sh writes this table) -->"
README_END = "<!-- results:end -->"


def option_table(s, path, intro):
    """Each method of an evaluation run with one option set (summary.json at `path`) against the default."""
    if not os.path.exists(path):
        return []
    a = json.load(open(path))
    lines = [intro + " Each cell: off -> on.", "",
             "| method | held: TPR at FPR <= 0.01 | tpr_at_fpr0 | auc | product_accuracy | fpr_at_default |",
             "|---|---|---|---|---|---|"]
    for m, v in a["methods"].items():
        d = s["methods"].get(m)
        if not d:
            continue
        held = lambda x: x.get("held", {}).get("tpr_at_fpr_0.01")
        cells = [f"{fmt(held(d))} -> {fmt(held(v))}"]
        cells += [f"{fmt(d[k])} -> {fmt(v[k])}" for k in ("tpr_at_fpr0", "auc", "product_accuracy", "fpr_at_default")]
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    return lines + [""]


def ambiguity_table(s, path):
    """Our methods with the object-level ratio test (ambiguityRatio 0.8) against the default (off)."""
    return option_table(s, path, "With the object-level ratio test (`setAmbiguityRatio(0.8)`; off by default): a "
                        "detection goes when another label's detection overlapping it has at least 0.8 times its "
                        "inliers.")


def distinctiveness_table(s, path):
    """Every method with the training-side ratio test (distinctiveness 0.8) against the default (off)."""
    if not os.path.exists(path):
        return []
    train = json.load(open(path))["timing"].get("train_ms")
    cost = (f" train() {fmt(s['timing'].get('train_ms'), 1)} -> {fmt(train, 1)} ms."
            if train is not None and s["timing"].get("train_ms") is not None else "")
    return option_table(s, path, "With the training-side ratio test (`ViewDatabase::setDistinctiveness(0.8)`; off by "
                        "default): a match to a training keypoint is kept only when it is closer than 0.8 times that "
                        "keypoint's distance to the nearest descriptor of another label. It filters the matches, so "
                        "the findHomography peers see it too." + cost)


def true_3d(path, method):
    """The positives that `method` labels right in a detections.csv (best detection per image, at any score):
    how many of those detections carry 3D evidence, and how many there are."""
    rows = [r for r in csv.DictReader(open(path))
            if r["method"] == method and r["label"] and r["detected_label"] == r["label"]]
    return sum(r["verified_3d"] == "1" for r in rows), len(rows)


def second_plane_table(s, run, path):
    """Our 3D methods without the second-plane search against the default (with it), in time and quality."""
    if not os.path.exists(path):
        return []
    a = json.load(open(path))
    lines = ["Without the second-plane search (`getTwoPlane()->setSecondPlaneSearch(false)`; on by default): the strict verdict then comes from H1 alone, and no "
             "detection has 3D evidence or a pose. verify ms over opencv_magsac's, each run its own. Each cell: "
             "search on -> off.", "",
             "| method | tpr_at_fpr0 | auc | product_accuracy | fpr_at_default | verify ms/query | over opencv_magsac "
             "| right labels with 3D evidence |", "|---|---|---|---|---|---|---|---|"]
    for m in ("homography3d", "combined"):
        d, v = s["methods"].get(m), a["methods"].get(m)
        if not d or not v:
            continue
        cells = [f"{fmt(d[k])} -> {fmt(v[k])}" for k in ("tpr_at_fpr0", "auc", "product_accuracy", "fpr_at_default")]
        cells.append(f"{fmt(d['verify_ms_per_query'], 2)} -> {fmt(v['verify_ms_per_query'], 2)}")
        peers = [x["methods"].get("opencv_magsac", {}).get("verify_ms_per_query") for x in (s, a)]
        cells.append(" -> ".join(fmt(x["methods"][m]["verify_ms_per_query"] / p, 2) if p else "-"
                                 for x, p in zip((s, a), peers)))
        counts = [true_3d(os.path.join(f, "detections.csv"), m) for f in (run, os.path.dirname(path))]
        cells.append(" -> ".join(f"{k} of {n}" for k, n in counts))
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    return lines + [""]


def readme_table(rec):
    """One table over the recognition sets: each method's held-out TPR at FPR <= 0.01 with its interval,
    its product accuracy and FPR at its default acceptance, and its verification time per query."""
    names = sorted(os.listdir(rec)) if os.path.isdir(rec) else []
    sums = {n: json.load(open(os.path.join(rec, n, "summary.json"))) for n in names}
    if not sums:
        return []
    methods = list(next(iter(sums.values()))["methods"])
    head = "| method | " + " | ".join(f"{n}: TPR at FPR <= 0.01 | accuracy (FPR) | ms" for n in names) + " |"
    lines = [head, "|---|" + "---|---|---|" * len(names)]
    for m in methods:
        cells = []
        for n in names:
            v = sums[n]["methods"].get(m)
            if v is None:
                cells += ["-", "-", "-"]
                continue
            cells += [ci(v.get("held", {}), "tpr_at_fpr_0.01"), f"{fmt(v['product_accuracy'])} ({fmt(v['fpr_at_default'])})",
                      fmt(v["verify_ms_per_query"], 2)]
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    return lines


def update_readme(readme, rec):
    """Replaces the README's results block, when it has one."""
    if not os.path.exists(readme):
        return
    text = open(readme).read()
    if README_BEGIN not in text or README_END not in text:
        return
    before, rest = text.split(README_BEGIN, 1)
    _, after = rest.split(README_END, 1)
    with open(readme, "w") as f:
        f.write(before + README_BEGIN + "\n" + "\n".join(readme_table(rec)) + "\n" + README_END + after)


def main(out, md):
    lines = ["# Results", "",
             "Generated by `bash scripts/results.sh` (do not edit by hand) on "
             f"{platform.machine()}, {os.cpu_count()} cores, OpenCV {opencv_version()}.",
             "Definitions: `example_recog3d_evaluate --help` and `example_recog3d_evaluate_geometry --help`.", ""]
    rec = os.path.join(out, "recognition")
    for name in sorted(os.listdir(rec)) if os.path.isdir(rec) else []:
        s = json.load(open(os.path.join(rec, name, "summary.json")))
        lines += [f"## recognition/{name}", "",
                  f"{s['n_train']} training views, {s['n_test']} test images "
                  f"({s['n_positive']} positive, {s['n_negative']} negative); SIFT extraction "
                  f"{fmt(s['timing']['extract_ms_per_image'], 1)} ms/image, matching "
                  f"{fmt(s['timing']['match_ms_per_query'], 1)} ms/query.", "",
                  "| method | tpr_at_fpr0 (one image decides) | auc | product_accuracy | tpr_at_default | "
                  "fpr_at_default | added_over_lowe | verify ms/query |",
                  "|---|---|---|---|---|---|---|---|"]
        for m, v in s["methods"].items():
            added = f"{v['added_over_lowe']}" + (f" ({v['added_strict_only']} strict only)" if m == "combined" else "")
            lines.append(f"| {m} | {fmt(v['tpr_at_fpr0'])} | {fmt(v['auc'])} | {fmt(v['product_accuracy'])} | "
                         f"{fmt(v['tpr_at_default'])} | {fmt(v['fpr_at_default'])} | {added} | "
                         f"{fmt(v['verify_ms_per_query'], 2)} |")
        if "combined_calibration" in s:
            c = s["combined_calibration"]
            folds = ", ".join(f"{f.get('classifier', 'tiered')} >= {fmt(f['threshold'])} ({f['images']} images)"
                              for f in c["folds"])
            lines += ["", f"combined's default acceptance: per fold, the operating point calibrated on the other "
                          f"folds (cost ratio {fmt(c['cost_ratio'], 2)}): {folds or 'none (too few positives)'}."]
        lines.append("")
        lines += robust_tables(s)
        lines += promises_table(s)
        lines += reliability_table(s, name)
        lines += hard_negatives(os.path.join(rec, name, "detections.csv"), list(s["methods"]), s["n_positive"])
        if "lowe" in s["methods"] and s["methods"]["lowe"]["fpr_at_default"]:
            half = 0.5 * s["methods"]["lowe"]["fpr_at_default"]
            lines += [f"The most any threshold gives at half of lowe's default FPR (FPR <= {half:.3f}; lowe's product "
                      f"accuracy at its default is {fmt(s['methods']['lowe']['product_accuracy'])}): " +
                      ", ".join(best_tpr_within(os.path.join(rec, name, "roc.csv"), list(s["methods"]), half)) + ".",
                      ""]
        lines += eq7_recognition(os.path.join(rec, name, "detections.csv"))
        lines += ambiguity_table(s, os.path.join(out, "ambiguity", name, "summary.json"))
        lines += distinctiveness_table(s, os.path.join(out, "distinctiveness", name, "summary.json"))
        lines += second_plane_table(s, os.path.join(rec, name),
                                    os.path.join(out, "no_second_plane", name, "summary.json"))
    geo = os.path.join(out, "geometry")
    if os.path.isdir(geo):
        lines += ["The geometry sets below match one image against one other, a single label: the object-level "
                  "and the training-side ratio tests compare labels, so neither can act there.", ""]
    for name in sorted(os.listdir(geo)) if os.path.isdir(geo) else []:
        s = json.load(open(os.path.join(geo, name, "summary.json")))
        lines += [f"## geometry/{name}", "", f"{s['n_pairs']} pairs.", "",
                  "| method | success | 3D | correct inliers | median H error px | median Sampson px | median precision | "
                  "median rot err deg | median t err deg | median ms |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        for m, v in s["methods"].items():
            lines.append(f"| {m} | {fmt(v['success_rate'], 2)} | {fmt(v['rate_3d'], 2)} | {v['correct_inliers']} | "
                         f"{fmt(v['median_h_error'], 2)} | {fmt(v['median_sampson'], 2)} | {fmt(v['median_precision'])} | "
                         f"{fmt(v['median_rot_err_deg'], 2)} | {fmt(v['median_t_err_deg'], 2)} | {fmt(v['median_ms'], 2)} |")
        pairs_csv = os.path.join(geo, name, "pairs.csv")
        rows = list(csv.DictReader(open(pairs_csv))) if os.path.exists(pairs_csv) else []
        per_pair = {(r["image1"], r["image2"]): consistent_of(r) for r in rows}
        known = [c for c in per_pair.values() if c is not None]
        if known:
            lines += ["", f"Matches consistent with the ground truth, over all pairs: {sum(known)} "
                          "(the most correct inliers a method can have)."]
        lines.append("")
        lines += eq7_geometry(rows)
        lines += pair_table(rows, list(s["methods"]))
    with open(md, "w") as f:
        f.write("\n".join(lines))
    update_readme(os.path.join(os.path.dirname(os.path.abspath(md)), "..", "README.md"), rec)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
