#!/usr/bin/python3
"""Writes doc/scale.md from the runs of scripts/scale.sh.

Each run in out/scale/<set>-<distractors>-<index>/ is reduced to the figures the tables show and kept, under its run
name, in doc/scale-runs.json, which is committed: doc/scale.md is written from every record there, so that a table of
runs made by several invocations, on several checkouts, can be written again. A new run of a name replaces its record.
"""
import json
import os
import re
import sys

from results_table import opencv_version

SETS = ["grocery-dev", "scenes3d-dev"]
RECORDS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "doc", "scale-runs.json")


def peak_gb(err_path):
    with open(err_path) as f:
        m = re.search(r"Maximum resident set size \(kbytes\): (\d+)", f.read())
    return int(m.group(1)) / 1024 / 1024 if m else float("nan")


def record(folder, run):
    """The figures of one run of out/scale that the tables show."""
    with open(os.path.join(folder, run, "summary.json")) as f:
        s = json.load(f)
    index = " ".join(filter(None, [s.get("built_index") or s.get("index") or "kdtree", s.get("index_parameters", "")]))
    apart = s.get("index_training", {})
    if apart.get("images", 0) > 0:
        trained = "read from the cache" if apart.get("cached") else f"{apart['train_ms'] / 1000:.0f} s"
        index += (f", trained apart on {apart['images']} photos ({apart['descriptors'] / 1e6:.2f}M "
                  f"descriptors, {trained})")
    m, t, db = s["methods"], s["timing"], s.get("database", {})
    model = s.get("model", {})
    name, n = re.match(r"(.+?)-(\d+)-", run).groups()
    return {"set": name, "distractors": int(n), "views": s["n_train"] + s.get("n_distractors", 0),
            "index": index, "labels": s.get("labels_per_keypoint", 1), "ratio": s.get("ratio", 0.8),
            "combined_accuracy": m["combined"]["product_accuracy"],
            "combined_tpr": m["combined"]["held"]["tpr_at_fpr_0.01"],
            "lowe_accuracy": m["lowe"]["product_accuracy"],
            "opencv_magsac_accuracy": m["opencv_magsac"]["product_accuracy"],
            "extract_ms": t["extract_ms_per_query"], "match_ms": t["match_ms_per_query"],
            "verify_ms": m["combined"]["verify_ms_per_query"], "train_s": t["train_ms"] / 1000,
            "bytes_per_keypoint": db["heap_bytes_per_keypoint"] if db.get("heap_bytes_per_keypoint", -1) >= 0 else None,
            "keypoints": db.get("keypoints"), "peak_gb": peak_gb(os.path.join(folder, run + ".err")),
            "model": model_record(model) if model.get("save_ms", -1) >= 0 else None}


def model_record(model):
    """The --model-file figures of a run; those of the mapped load when the tool measured it."""
    r = {"mb": model["bytes"] / 2 ** 20, "save_s": model["save_ms"] / 1000, "load_s": model["load_ms"] / 1000,
         "add_view_ms": model["add_view_ms"], "rebuilds": bool(model["add_view_needs_train"])}
    if "mapped" in model:
        r.update({"mapped": model["mapped"], "load_heap_mb": model["load_heap_bytes"] / 2 ** 20,
                  "load_mapped_s": model["load_mapped_ms"] / 1000,
                  "load_mapped_heap_mb": model["load_mapped_heap_bytes"] / 2 ** 20,
                  "add_view_mapped_ms": model["add_view_mapped_ms"], "match_queries": model["match_queries"],
                  "match_loaded_ms": model["match_loaded_ms"], "match_mapped_ms": model["match_mapped_ms"]})
    return r


def sharding(measured):
    """The section on databases beyond one machine, with the per-shard figures of the largest measured runs."""
    lines = ["", "## Beyond one machine", "",
             "Views shard by view id (contiguous ranges, so that new views go to the last shard). A query goes to "
             "every shard; each returns the k nearest neighbours of every query keypoint with their distances "
             "and global view ids, and the merge keeps the k nearest of their union. Each of the k nearest of the "
             "whole database is among the k nearest of its own shard, so with exact shards the merged neighbours "
             "are exactly those of one index, and the other-label ratio test (and several labels per keypoint) "
             "runs on them unchanged: it needs the k nearest and their labels, which are global. With approximate "
             "shards the merge is as approximate as each shard. Voting and verification run once, on the merged "
             "matches, beside the views' keypoints (kept with the merge, or returned with the matches). FAISS "
             "serves the shards within one machine (`IndexShards` over threads or GPUs merges in the same way); "
             "across machines, a vector database that shards, or a gather service over FAISS processes. None of "
             "this is built here.", ""]
    if not measured:
        return lines
    lines += ["Per-shard figures, from the largest run of each index asked for above (an inverted file asked for "
              "without its list count is one index, whatever count it took): the database's heap per keypoint "
              "and the match time per query as measured at that run's size, the heap that 10^5 such views would "
              "take (scaled with the keypoints, the index's fixed part too, so an upper bound), and the shards of "
              "at most 8 GB that 10^6 and 10^7 views would "
              "need. A shard of more views than the run's matches more slowly than measured here (an inverted "
              "file with the same lists scans longer lists), and the merge's traffic (k neighbours per query "
              "keypoint from every shard) is not measured.", "",
              "| set | views | index | keypoints per view | database B/kp | match ms | GB per 10^5 views | "
              "shards of <= 8 GB for 10^6 / 10^7 views |",
              "|---|---|---|---|---|---|---|---|"]
    largest = {}  # by the index asked for (the run's name after <set>-<distractors>-)
    for run, r in measured:
        asked = (r["set"], run[len(f"{r['set']}-{r['distractors']}-"):])
        if r["views"] >= largest.get(asked, {"views": 0})["views"]:
            largest[asked] = r
    for r in sorted(largest.values(), key=lambda r: (r["set"], r["views"], r["index"])):
        per_view = r["keypoints"] / max(r["views"], 1)
        per_kp = r["bytes_per_keypoint"]
        gb = per_kp * per_view * 1e5 / 2 ** 30
        per_shard = max(1, int(8 / (per_kp * per_view) * 2 ** 30))  # views in 8 GB
        lines.append(f"| {r['set']} | {r['views']} | {r['index']} | {per_view:.0f} | {per_kp:.0f} | "
                     f"{r['match_ms']:.1f} | {gb:.1f} | {-(-10 ** 6 // per_shard)} / {-(-10 ** 7 // per_shard)} |")
    return lines


def persistence(measured):
    """The save, load and add-a-view figures of the runs that measured them (--model-file)."""
    rows = [r for _, r in measured if r["model"]]
    if not rows:
        return []
    lines = ["", "## Saving, loading and adding a view", "",
             "Runs with `--model-file`: `HoughRecognizer::save()` of the trained recognizer (the model, and the "
             "data file beside it with the views' keypoints and descriptors, and the kd-tree's trees or the FAISS "
             "index; save() reads the model back before it replaces a previous one), "
             "`HoughRecognizer::load()` of it into a fresh recognizer, and one more view (the features of the "
             "set's first test image) added to the loaded one and timed until it is searchable: with the "
             "kd-tree that includes the train() that rebuilds it, a FAISS index grows in place. The peak "
             "memory of these runs includes the loaded copy.", "",
             "| set | views | index | model MB | save s | load s | add a view ms | rebuilds for it |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        m = r["model"]
        lines.append(f"| {r['set']} | {r['views']} | {r['index']} | {m['mb']:.0f} | {m['save_s']:.1f} | "
                     f"{m['load_s']:.1f} | {m['add_view_ms']:.1f} | {'yes' if m['rebuilds'] else 'no'} |")
    mapped = [r for r in rows if r["model"].get("mapped") is not None]
    if not mapped:
        return lines
    lines += ["", "The same model loaded again with its index mapped (`HoughRecognizer::load()` with `mapIndex`), "
              "in the same run: load time and the heap each load added (a mapped inverted file's lists are pages "
              "of the data file, not heap), matching the first test images against each loaded model, one query at "
              "a time on every core (the model read whole first; the data file was just written, so its pages were "
              "in the page cache; the table above times each query on one core, two queries at once), and one more "
              "view added to the mapped one, which first copies the lists into memory.", "",
              "| set | views | index | mapped | load s: whole / mapped | load heap MB: whole / mapped | "
              "match ms: whole / mapped (queries) | add a view to the mapped ms |",
              "|---|---|---|---|---|---|---|---|"]
    for r in mapped:
        m = r["model"]
        lines.append(f"| {r['set']} | {r['views']} | {r['index']} | {'yes' if m['mapped'] else 'no'} | "
                     f"{m['load_s']:.2f} / {m['load_mapped_s']:.2f} | {m['load_heap_mb']:.0f} / "
                     f"{m['load_mapped_heap_mb']:.0f} | {m['match_loaded_ms']:.1f} / {m['match_mapped_ms']:.1f} "
                     f"({m['match_queries']}) | {m['add_view_mapped_ms']:.0f} |")
    return lines


def main(folder, out, sizes):
    lines = ["# Scale: the recognition dev sets among distractor views", "",
             "Generated by `bash scripts/scale.sh` (do not edit by hand), OpenCV " + opencv_version() + ". Each row is "
             "one `example_recog3d_evaluate` run on one machine: the set's own training views plus N distractor "
             "views (`--distractors`), seeded 200-400 px crops of COCO photos (`distractors/coco256`) and of other "
             "sets' images (for grocery-dev the geometry sets and scenes3d-dev, for scenes3d-dev grocery-dev; "
             "`scripts/make_distractors.py`), never of the measured set. Features are SIFT; the index is the "
             "ViewDatabase engine (`--index`): kdtree, the default, is the module's FLANN kd-tree (64 checks); "
             "the others are FAISS factory strings as built (an inverted file asked for without its list count, "
             "`IVF_HNSW32,PQ32`, shows the count it took from the database's size), with the search parameters "
             "shown, else FAISS's defaults "
             "(HNSW: efSearch 16). An index trained apart was trained once, before the views were added, on the "
             "descriptors of the 256 whole COCO photos (`--index-training`, ViewDatabase::trainIndex(); "
             "RECOG3D_SCALE_INDEX_TRAINING=coco256), in the time shown, or read from the index an earlier run "
             "trained on the same descriptors (`--feature-cache`, which also keeps the distractor and training "
             "images' features); train s is then adding the views to it. "
             "Without it an index is trained on the views' descriptors at train() "
             "(in train s). Labels is the matches kept per query keypoint (`--labels-per-keypoint`, "
             "ViewDatabase::setLabelsPerKeypoint; 1, the default, is Lowe's ratio test), and ratio that test's "
             "threshold (`--ratio`, ViewDatabase::setRatio; 0.8 by default, 1 keeps each keypoint's nearest "
             "labels untested). The rows come from "
             "several invocations of scale.sh, on machines of one kind (2 cores, 24 GB): each run's figures are "
             "kept in `doc/scale-runs.json` (a run in out/scale replaces its record there). "
             "Accuracy is product accuracy at the method's default "
             "acceptance; TPR is held TPR at FPR <= 0.01 (calibrated on other folds). Times per query: SIFT "
             "extraction of the query, matching against every view, and vote + verification. Peak memory is the "
             "whole run's (every test image's features are held for the methods). Database B/kp is the heap the "
             "trained database holds per keypoint (in use after train() less before the views' extraction; - in "
             "runs of a tool that did not report it).", "",
             "| set | distractors | views | index | labels | ratio | combined accuracy | combined TPR | "
             "lowe accuracy | opencv_magsac accuracy | extract ms | match ms | combined vote+verify ms | train s | "
             "database B/kp | peak GB |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    records = {}
    if os.path.exists(RECORDS):
        with open(RECORDS) as f:
            records = json.load(f)
    if os.path.isdir(folder):
        for run in os.listdir(folder):
            if os.path.exists(os.path.join(folder, run, "summary.json")):
                records[run] = record(folder, run)
    with open(RECORDS, "w") as f:
        json.dump(records, f, indent=1, sort_keys=True)
        f.write("\n")
    for r in records.values():
        r.setdefault("ratio", 0.8)  # runs of a tool that did not report it had Lowe's 0.8
    measured = []  # runs that report their database, with labels 1: (run, record)
    for name in SETS:
        found = {r["distractors"] for r in records.values() if r["set"] == name}
        for n in sorted(found | {int(s) for s in sizes}):
            prefix = f"{name}-{n}-"
            engines = sorted((run[len(prefix):] for run in records if run.startswith(prefix)),
                             key=lambda e: (not e.startswith("kdtree"), e))
            for engine in engines:
                run = prefix + engine
                r = records[run]
                per_kp = r["bytes_per_keypoint"]
                if per_kp is not None and r["labels"] == 1 and r["ratio"] == 0.8:
                    measured.append((run, r))
                lines.append(
                    f"| {name} | {n} | {r['views']} | {r['index']} | {r['labels']} | {r['ratio']:g} | "
                    f"{r['combined_accuracy']:.3f} | "
                    f"{r['combined_tpr']:.3f} | {r['lowe_accuracy']:.3f} | {r['opencv_magsac_accuracy']:.3f} | "
                    f"{r['extract_ms']:.1f} | {r['match_ms']:.1f} | {r['verify_ms']:.2f} | {r['train_s']:.1f} | "
                    f"{'-' if per_kp is None else f'{per_kp:.0f}'} | {r['peak_gb']:.2f} |")
    lines += persistence(measured)
    lines += sharding(measured)
    lines.append("")
    with open(out, "w") as f:
        f.write("\n".join(lines))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], sys.argv[3:])
