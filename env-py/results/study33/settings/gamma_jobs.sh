#!/bin/bash
# One run of the discount measurement (BENCHMARKS.md, "Training settings of the study"):
#   env-py/results/study33/settings/gamma_jobs.sh TASK G SEED    (G: 1 or 0995)
# into runs/gamma/TASK/gG/seedSEED (validation.csv: the curve). A finished run is skipped.
set -e
cd "$(dirname "$0")/../../../.."
task=$1; g=$2; seed=$3
suffix=""; [ "$task" = launch ] && suffix=_launch
out=runs/gamma/$task/g$g/seed$seed
[ -f "$out/model.zip" ] && exit 0
mkdir -p "$out"
.venv/bin/python -m clutch_env train --backend sbx --task "$task" --base slip_control:tuned \
  --hyperparams "env-py/results/study33/settings/gamma$g$suffix.yml" --validate-every 500000 \
  --seed "$seed" --out "$out" --no-progress-bar > "$out/train.log" 2>&1
