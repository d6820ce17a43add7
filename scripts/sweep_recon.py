#!/usr/bin/python3
"""Sweep of ORMA fit configurations on a development dataset (docs/reconstruction.md, "Development
protocol"): every variant is run with `paw4d-recon run --all`, scored with `paw4d-eval`, and one
row per variant goes into a Markdown table (sequence means) with the fit's own statistics
(epochs, how many fits stopped at the cap, wall time).

Never run it on the reported eval set: the defaults are chosen on a dev set generated with
distinct seeds (`paw4d-gen demo --seed ...`).

Usage:
  scripts/sweep_recon.py --dataset DEV/dataset --out SWEEP --variants variants.json [--build build]
  scripts/sweep_recon.py ... --coordinate axes.json      # coordinate search instead of a list
  scripts/sweep_recon.py ... --jobs 2 --recon-args '--animal-size 0.86'
  scripts/sweep_recon.py ... --sequences bearT4_walk_follow,foxU7_walk_fixed   # a subset (one --seq run each)
  scripts/sweep_recon.py ... --recon-args '--animal-size 0.86 --priors PRIORS --no-both-ends' \
                             --eval-args '--world-align auto'                 # estimated priors

variants.json: {"name": {"config": {FitConfig keys, "weights": {...}}, "flags": ["--no-rsc", ...],
                         "build": "other/build (optional: that build's paw4d-recon)"}, ...}
axes.json:     {"base": {"config": {...}, "flags": [...]}, "objective": "iou",
                "axes": {"lr_pose": [0.01, 0.02, 0.04], "weights.boundary": [0.1, 0.2]}}
The coordinate search walks the axes in order; on each it runs every value with the best values
found so far on the other axes and keeps the value with the best objective (sequence mean;
higher is better for iou/iou3d, lower for chamfer/traj_rmse/pa_mpjpe).
"""
import argparse
import concurrent.futures
import copy
import glob
import json
import os
import subprocess
import sys
import time

METRICS = [("iou", "IoU ↑"), ("iou3d", "IoU3D ↑"), ("chamfer", "Chamfer (m) ↓"), ("traj_rmse", "traj. RMSE (m) ↓"),
           ("pa_mpjpe", "PA-MPJPE (mm) ↓")]
LOWER_IS_BETTER = {"chamfer", "traj_rmse", "pa_mpjpe"}


def run(cmd, log):
    with open(log, "w") as f:
        return subprocess.call(cmd, stdout=f, stderr=subprocess.STDOUT)


def fit_stats(pred):
    """Epochs, stop reasons, final fit IoU and seconds from every sequence's fit_log.json."""
    logs = [json.load(open(p)) for p in sorted(glob.glob(os.path.join(pred, "*", "fit_log.json")))]
    if not logs:
        return {}
    capped = sum(1 for l in logs if l["stop_reason"] == "max_iterations")
    return {"sequences": len(logs), "epochs_mean": sum(l["iterations"] for l in logs) / len(logs),
            "at_cap": capped, "fit_iou": sum(l["final"]["mean_iou"] for l in logs) / len(logs),
            "seconds": sum(l["seconds"] for l in logs)}


def run_variant(args, name, variant):
    pred = os.path.join(args.out, "pred", name)
    res = os.path.join(args.out, "results", name + ".json")
    os.makedirs(os.path.dirname(res), exist_ok=True)
    cfg = os.path.join(args.out, "configs", name + ".json")
    os.makedirs(os.path.dirname(cfg), exist_ok=True)
    with open(cfg, "w") as f:
        json.dump(variant.get("config", {}), f, indent=1)
    build = variant.get("build", args.build)  # a variant may name another build (e.g. main's, for the old defaults)
    recon = [os.path.join(build, "bin", "paw4d-recon"), "run", "--out", pred, "--config", cfg,
             "--method-name", name] + args.recon_args.split() + list(variant.get("flags", []))
    start = time.time()
    if args.sequences:  # one `--seq` run per sequence into the same prediction folder
        rc = 0
        for seq in args.sequences.split(","):
            rc = max(rc, run(recon + ["--seq", os.path.join(args.dataset, seq)],
                             os.path.join(args.out, f"{name}.{seq}.recon.log")))
    else:
        rc = run(recon + ["--all", args.dataset], os.path.join(args.out, name + ".recon.log"))
    wall = time.time() - start
    row = {"name": name, "variant": variant, "recon_rc": rc, "wall_s": wall, "fit": fit_stats(pred), "metrics": {}}
    if os.path.exists(os.path.join(pred, "manifest.json")):
        ev = [os.path.join(args.build, "bin", "paw4d-eval"), "--pred", pred, "--gt", args.dataset, "--split", "all",
              "--allow-missing", "--out", res] + args.eval_args.split()
        row["eval_rc"] = run(ev, os.path.join(args.out, name + ".eval.log"))
        if row["eval_rc"] == 0:
            scored = json.load(open(res))
            mean = scored["summary"]["sequence_mean"]
            row["metrics"] = {k: mean.get(k) for k, _ in METRICS}
            row["per_sequence"] = {s["name"]: {k: s["metrics"].get(k) for k, _ in METRICS} for s in scored["sequences"]}
    print(f"{name}: " + ", ".join(f"{k} {v:.4g}" for k, v in row["metrics"].items() if v is not None) +
          f" ({wall:.0f} s)", file=sys.stderr, flush=True)
    return row


def fmt(v, k):
    if v is None:
        return "–"
    return f"{v:.1f}" if k == "pa_mpjpe" else (f"{v:.4f}" if k in ("chamfer", "traj_rmse") else f"{v:.3f}")


def write_table(args, rows):
    lines = ["| variant | " + " | ".join(h for _, h in METRICS) + " | epochs | at cap | fit IoU | fit s |",
             "|---|" + "---:|" * (len(METRICS) + 4)]
    for r in rows:
        f = r["fit"]
        lines.append(f"| {r['name']} | " + " | ".join(fmt(r["metrics"].get(k), k) for k, _ in METRICS) +
                     f" | {f.get('epochs_mean', 0):.0f} | {f.get('at_cap', '–')}/{f.get('sequences', '–')} | "
                     f"{f.get('fit_iou', 0):.3f} | {f.get('seconds', 0):.0f} |")
    # Per sequence: IoU3D of every variant (the 3-D metric the sequence means hide most).
    names = sorted({n for r in rows for n in r.get("per_sequence", {})})
    if names:
        lines += ["", "IoU3D per sequence:", "", "| sequence | " + " | ".join(r["name"] for r in rows) + " |",
                  "|---|" + "---:|" * len(rows)]
        for n in names:
            lines.append(f"| {n} | " + " | ".join(fmt(r.get("per_sequence", {}).get(n, {}).get("iou3d"), "iou3d")
                                                 for r in rows) + " |")
    with open(os.path.join(args.out, "sweep.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    with open(os.path.join(args.out, "sweep.json"), "w") as f:
        json.dump(rows, f, indent=1)
    print("\n".join(lines))


def set_key(config, dotted, value):
    keys = dotted.split(".")
    node = config
    for k in keys[:-1]:
        node = node.setdefault(k, {})
    node[keys[-1]] = value


def coordinate_search(args, spec):
    base = spec.get("base", {})
    objective = spec.get("objective", "iou")
    sign = -1 if objective in LOWER_IS_BETTER else 1
    best = copy.deepcopy(base)
    rows = []
    for axis, values in spec["axes"].items():
        scored = []
        for value in values:
            variant = copy.deepcopy(best)
            set_key(variant.setdefault("config", {}), axis, value)
            name = f"{axis}={value}".replace("/", "_")
            row = run_variant(args, name, variant)
            rows.append(row)
            score = row["metrics"].get(objective)
            if score is not None:
                scored.append((sign * score, value))
        if scored:
            set_key(best.setdefault("config", {}), axis, max(scored)[1])
        write_table(args, rows)
    with open(os.path.join(args.out, "best.json"), "w") as f:
        json.dump(best, f, indent=1)
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dataset", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--build", default="build")
    ap.add_argument("--variants", help="JSON file: name -> {config, flags}")
    ap.add_argument("--coordinate", help="JSON file: {base, objective, axes}")
    ap.add_argument("--jobs", type=int, default=1, help="with --variants: variants run at once (default 1)")
    ap.add_argument("--recon-args", default="", help="extra arguments for every `paw4d-recon run` "
                    "(e.g. '--animal-size 0.86', as scripts/demo.sh passes)")
    ap.add_argument("--eval-args", default="", help="extra arguments for every `paw4d-eval` (e.g. '--world-align auto' "
                    "for priors of their own world)")
    ap.add_argument("--sequences", default="", help="comma-separated sequence names of --dataset to fit (one "
                    "`paw4d-recon run --seq` each) instead of `--all`")
    args = ap.parse_args()
    if bool(args.variants) == bool(args.coordinate):
        ap.error("give exactly one of --variants and --coordinate")
    os.makedirs(args.out, exist_ok=True)
    if args.variants:
        spec = json.load(open(args.variants))
        # --jobs N runs N variants at once (each `paw4d-recon run` also uses every core through
        # TBB; with the same inputs the results do not depend on it: the fit is deterministic).
        with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
            rows = list(pool.map(lambda item: run_variant(args, *item), spec.items()))
        write_table(args, rows)
    else:
        coordinate_search(args, json.load(open(args.coordinate)))


if __name__ == "__main__":
    main()
