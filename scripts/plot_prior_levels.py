#!/usr/bin/python3
"""Headline metrics of ORMA on simulated priors against the prior noise level (docs/results.md).

Usage:
  scripts/plot_prior_levels.py --out docs/images/prior_levels.png [--title TEXT] \
      [--reference results/orma-gt-cameras.json] LEVEL=results.json [LEVEL=results.json ...]

Each LEVEL=FILE is a paw4d-eval results.json (docs/formats/results.md) of a reconstruction on
`paw4d-gen priors --level LEVEL` priors; --reference is the run with the dataset's cameras, masks
and depth, drawn as a dashed line. The values are the per-sequence means (summary.sequence_mean).
--title names the data (default: "dev set"); the figure always says the priors are simulated.
Also prints the table as Markdown. Needs python3-matplotlib (scripts/install-deps.sh).
Tested by tests/python/test_plot_prior_levels.py.
"""
import argparse
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

# (metric, label, better) of the demo table in docs/results.md.
HEADLINE = [
    ("iou", "IoU", "higher"),
    ("psnr", "PSNR (dB)", "higher"),
    ("gmsd", "LPIPS-proxy (GMSD)", "lower"),
    ("iou3d", "IoU3D", "higher"),
    ("chamfer", "Chamfer (m)", "lower"),
    ("traj_rmse", "Trajectory RMSE (m)", "lower"),
    ("pa_mpjpe", "PA-MPJPE (mm)", "lower"),
]


def load(path):
    try:
        with open(path) as f:
            r = json.load(f)
    except (OSError, ValueError) as e:
        sys.exit(f"plot_prior_levels: {path}: {e}")
    if r.get("format") != "paw4d.results":
        sys.exit(f"plot_prior_levels: {path}: not a paw4d.results file (format {r.get('format')!r})")
    return r["summary"]["sequence_mean"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="PNG to write")
    ap.add_argument("--reference", help="results.json of the run with the dataset's cameras (dashed line)")
    ap.add_argument("--title", default="dev set", help="which data the runs are on (shown in the figure's title)")
    ap.add_argument("levels", nargs="+", metavar="LEVEL=RESULTS", help="noise level and its results.json")
    a = ap.parse_args()
    points = []
    for item in a.levels:
        level, sep, path = item.partition("=")
        if not sep:
            sys.exit(f"plot_prior_levels: '{item}' is not LEVEL=RESULTS")
        try:
            points.append((float(level), load(path)))
        except ValueError:
            sys.exit(f"plot_prior_levels: level '{level}' is not a number")
    points.sort(key=lambda p: p[0])
    if len(points) < 2:
        sys.exit("plot_prior_levels: need at least two levels")
    ref = load(a.reference) if a.reference else None
    metrics = [m for m in HEADLINE if any(p[1].get(m[0]) is not None for p in points)]

    cols = 4
    rows = (len(metrics) + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.6 * rows), squeeze=False)
    for ax, (name, label, better) in zip(axes.flat, metrics):
        xs = [p[0] for p in points if p[1].get(name) is not None]
        ys = [p[1][name] for p in points if p[1].get(name) is not None]
        ax.plot(xs, ys, "o-", color="tab:blue", label="simulated priors")
        if ref is not None and ref.get(name) is not None:
            ax.axhline(ref[name], ls="--", color="tab:gray", label="GT cameras, masks, depth")
        ax.set_title(f"{label} ({'↑' if better == 'higher' else '↓'})", fontsize=9)
        ax.set_xlabel("prior noise level (paw4d-gen priors --level)", fontsize=7)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(metrics):]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=6)
    fig.suptitle(f"ORMA on simulated priors ({a.title}; paw4d-gen priors, a simulation, not MegaSaM/SAM output)",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(a.out, dpi=110)

    head = "| level | " + " | ".join(m[1] for m in metrics) + " |"
    print(head)
    print("|" + "---|" * (len(metrics) + 1))
    if ref is not None:
        print("| GT | " + " | ".join(f"{ref.get(m[0]):.4g}" if ref.get(m[0]) is not None else "–" for m in metrics) + " |")
    for level, s in points:
        print(f"| {level:g} | " + " | ".join(f"{s.get(m[0]):.4g}" if s.get(m[0]) is not None else "–" for m in metrics) + " |")


if __name__ == "__main__":
    main()
