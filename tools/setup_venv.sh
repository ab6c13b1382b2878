#!/usr/bin/env bash
# Creates tools/.venv with the Python peers used by the fixture and benchmark scripts in tools/.
# Only tools/ scripts need it; the Rust code and CI never do.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
venv="$here/.venv"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
"$venv/bin/pip" install -q --upgrade pip
"$venv/bin/pip" install -q numpy scipy scikit-learn "gymnasium[box2d,classic-control]>=1.0" pygame
# torch 2.16 removed torch.jit.script, which linear_operator (GPyTorch) still decorates with.
"$venv/bin/pip" install -q "torch<2.16" gpytorch pytorch-mppi stable-baselines3
"$venv/bin/pip" install -q "gymnasium[mujoco]" matplotlib
"$venv/bin/python" -c "import gymnasium, sklearn, torch, gpytorch; print('venv ok', gymnasium.__version__, torch.__version__, gpytorch.__version__)"
