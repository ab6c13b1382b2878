#!/usr/bin/env bash
# The FSVI residual's settings probe behind docs/design/sim2gp.md ("κ = 3 in the preset"): the
# cart-pole preset cartpole-swingup-sim2gp-fsvi with one [model.fsvi] setting changed per run,
# seed 0, 5 model-based episodes; prints each variant's last-episode RMSE / 95 % coverage on
# random states and on the next episode. Needs a release build (cargo build --release -p gprl-cli).
#   bash tools/fsvi_residual_probe.sh [SEED] [OUT]      (OUT must not exist; default runs/fsvi-probe)
set -euo pipefail
seed="${1:-0}"
out="${2:-runs/fsvi-probe}"
gprl="${GPRL_BIN:-target/release/gprl}"
[ -e "$out" ] && { echo "$out exists: choose another folder" >&2; exit 1; }
mkdir -p "$out"
base=crates/experiments/configs/mbrl/cartpole-swingup-sim2gp-fsvi.toml
# name | sed expression applied to the preset (its [model.fsvi] has kl_weight = 3.0)
variants=(
  "kl1|s/^kl_weight = 3.0/kl_weight = 1.0/"
  "kl3|s/^kl_weight = 3.0/kl_weight = 3.0/"
  "kl10|s/^kl_weight = 3.0/kl_weight = 10.0/"
  "kl3-var2|s/^variance_scale = 1.0/variance_scale = 2.0/"
  "kl1-m128|s/^kl_weight = 3.0/kl_weight = 1.0\nmeasurement_uniform = 128/"
  "kl1-ls0.1|s/^kl_weight = 3.0/kl_weight = 1.0/;s/^lengthscale_fraction = 0.25/lengthscale_fraction = 0.1/"
)
for v in "${variants[@]}"; do
  name="${v%%|*}"
  f="$out/$name.toml"
  sed -e "${v#*|}" "$base" > "$f"
  "$gprl" mbrl --preset "$f" --seed "$seed" --json 2>/dev/null | tail -1 > "$out/$name.json"
  python3 - "$name" "$out/$name.json" <<'PY'
import json, sys
v = json.loads(open(sys.argv[2]).read())
print(f"{sys.argv[1]:10s} random states {v['rmse'][-1]:.4f} / {v['coverage95'][-1]:.2f}   "
      f"next episode {v['episode_rmse'][-1]:.4f} / {v['episode_coverage95'][-1]:.2f}   "
      f"episodes to solve {v['episodes_to_solve']}")
PY
done
