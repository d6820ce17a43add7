#!/usr/bin/env bash
# The README's main command: the whole PAW4D pipeline on the built-in default data.
#   generate (procedural animals -> plan -> Blender render -> validate -> stats)
#   -> reconstruct (ORMA and its ablations, plus the initialisation as a reference baseline;
#      ORMA again on simulated priors: `paw4d-gen priors`, a simulation of MegaSaM/SAM-like inputs)
#   -> evaluate -> leaderboard
# Usage: scripts/demo.sh [BUILD_DIR] [OUT_DIR]
# DEMO_VARIANTS="orma init-only ..." runs only these reconstruction variants (names below; the
# simulated-priors row always runs); default: all of them.
set -euo pipefail
build=${1:-build}
out=${2:-demo_out}
bin="$build/bin"
mkdir -p "$out"

step() { printf '\n== %s ==\n' "$*" >&2; }

step "1/4 generate the demo dataset (paw4d-gen demo)"
# Writes $out/gen/{animals,plan.json,dataset,stats...}; the dataset itself is $out/gen/dataset.
"$bin/paw4d-gen" demo --out "$out/gen"
dataset="$out/gen/dataset"

step "2/4 reconstruct with ORMA and ablations (paw4d-recon)"
# The paper's ablation rows (Table 3) that the built-in data can reproduce, plus the
# initialisation as a reference baseline.
declare -A variants=(
  [orma]=""
  # The reference stage's one-view shape and L_RSC are off by default since the issue-17 dev
  # sweep (docs/reconstruction.md "Development protocol"); these rows switch them on.
  [orma-reference-shape]="--reference-shape"
  [orma-rsc]="--weight rsc=0.5"
  # L_pts, the 3-D depth term, is on by default since this sweep's second round; this row removes it.
  [orma-no-depth-points]="--weight depth_points=0"
  # Both ends (the default since the same round): this row fits from the placement only.
  [orma-one-end]="--no-both-ends"
  # Fitted instance offsets (on by default since the same issue's last round): this row keeps the preset's shape.
  [orma-no-fit-offsets]="--no-fit-offsets"
  [orma-no-depth]="--no-depth"
  [orma-no-temporal]="--no-temporal"
  [orma-no-temporal-depth]="--no-temporal --no-depth"
  [orma-fused-shape]="--reference-shape --shape-frames 6"
  [init-only]="--iterations 0"
)
all_names=(orma orma-reference-shape orma-rsc orma-no-depth-points orma-one-end orma-no-fit-offsets orma-no-depth orma-no-temporal orma-no-temporal-depth orma-fused-shape init-only)
read -r -a names <<< "${DEMO_VARIANTS:-${all_names[*]}}"
for name in "${names[@]}"; do
  [ -n "${variants[$name]+set}" ] || { echo "demo.sh: unknown variant '$name' in DEMO_VARIANTS (known: ${all_names[*]})" >&2; exit 2; }
done
label() { if [ "$1" = orma ]; then echo "ORMA (GT cameras)"; else echo "$1"; fi; }
# Every ORMA run fits in the world estimated from its scene (docs/reconstruction.md "Estimated
# priors"), whose scale assumes the generator's animals are 0.86 x their species preset (measured
# on the dev set): the same --animal-size for the GT-camera runs and the priors run, so that both
# normalise the fit the same way.
animal_size=0.86
for name in "${names[@]}"; do
  # shellcheck disable=SC2086
  "$bin/paw4d-recon" run --all "$dataset" --out "$out/predictions/$name" --method-name "$(label "$name")" \
    --animal-size "$animal_size" ${variants[$name]}
done
# The paper's two ORMA rows: with the dataset's cameras (the run "orma" above) and with estimated
# priors. Here the priors are SIMULATED from the dataset's ground truth (docs/generator.md,
# "priors"): cameras and depth in a randomly moved and scaled world with level-1 noise, noisy
# masks. They are not MegaSaM or SAM output. The priors carry no metric scale: the world scale
# uses the same assumed animal size as the runs above. L_pts is off for estimated depth, as
# docs/reconstruction.md recommends from the dev set (its 3-D distances follow the priors' depth
# errors: IoU3D 0.15 with it at the default 120, 0.28 without, 6 dev sequences at level 1).
"$bin/paw4d-gen" priors "$dataset" --out "$out/priors" --level 1 --seed 0 --force
"$bin/paw4d-recon" run --all "$dataset" --priors "$out/priors" --out "$out/predictions/orma-simulated-priors" \
  --method-name "ORMA (simulated priors)" --animal-size "$animal_size" --weight depth_points=0

step "3/4 evaluate (paw4d-eval)"
mkdir -p "$out/results"
for name in "${names[@]}"; do
  "$bin/paw4d-eval" --pred "$out/predictions/$name" --gt "$dataset" --split all \
    --out "$out/results/$name.json"
done
# A prediction in its own world: one similarity per sequence to the dataset's world (docs/metrics.md).
"$bin/paw4d-eval" --pred "$out/predictions/orma-simulated-priors" --gt "$dataset" --split all \
  --world-align auto --out "$out/results/orma-simulated-priors.json"

step "4/4 leaderboard (paw4d-board)"
results=()
for name in "${names[@]}"; do results+=("$out/results/$name.json"); done
# --overlays 3: overlay frames in the page's drill-down from the dataset and prediction
# directories the results record (explicit, so a missing directory fails the demo).
"$bin/paw4d-board" "${results[@]}" "$out/results/orma-simulated-priors.json" --overlays 3 --out "$out/leaderboard"
# The same files as an ablation table: every row tested against the full method (first row).
"$bin/paw4d-board" "${results[@]}" --overlays 3 --ablation --title "ORMA ablation (demo data)" --out "$out/leaderboard"

printf '\nDemo finished. Dataset: %s/gen/dataset  Leaderboard: %s/leaderboard/leaderboard.md (and .html)\n' "$out" "$out" >&2
