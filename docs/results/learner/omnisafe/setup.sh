#!/usr/bin/env bash
# The OmniSafe probe's own venv (issue 24, item 3): OmniSafe 0.5.0 next to this repo's package.
#
#   bash docs/results/learner/omnisafe/setup.sh      # creates .venv-omnisafe at the repo root
#
# OmniSafe 0.5.0 does not install with its own requirements here: safety-gymnasium 1.0.0 pins
# pygame 2.1.0 (fails to build), gymnasium 0.28.1 and mujoco 2.3.3, which clash with the package's
# gymnasium 1.x and mujoco >= 3. So omnisafe goes in with --no-deps, followed by only the modules it
# imports when it loads (importing omnisafe at all loads every algorithm, logger and plotter), and
# the repo's package last, whose requirements (jax, mujoco, gymnasium 1.x) are then the ones in force.
# `pip check` still lists omnisafe's unmet pins (safety-gymnasium, typer, pandas==2.0.3): expected.
# Re-running it on an existing venv only tops it up. OMNISAFE_VENV=DIR puts the venv elsewhere.
set -euo pipefail

repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/../../../.." && pwd)"
venv="${OMNISAFE_VENV:-$repo/.venv-omnisafe}"
python="${PYTHON:-python3}"

"$python" -c 'import sys; sys.exit(sys.version_info < (3, 11))' \
  || { echo "setup.sh: needs Python >= 3.11 (set PYTHON=...)" >&2; exit 1; }
[ -x "$venv/bin/python" ] || "$python" -m venv "$venv"
pip=("$venv/bin/python" -m pip install --quiet)

# torch: exactly this pin. A CPU wheel of it is served here; any other torch spec resolves to a
# multi-GB CUDA build.
"${pip[@]}" torch==2.13.0

# OmniSafe itself, without its requirements (see above).
"${pip[@]}" --no-deps omnisafe==0.5.0

# What `import omnisafe` needs at load time, found by importing it and fixing each error (versions
# as tested). safety-gymnasium is NOT installed: 1.0.0 fails to import with gymnasium 1.x, and
# run_omnisafe.py puts an empty stand-in module in its place (OmniSafe's Safety-Gymnasium env classes
# import it; the probe never builds one).
omnisafe_imports=(
  rich==15.0.0          # console, tables and progress bars of the logger and the on-policy adapter
  wandb==0.31.0         # imported by omnisafe.common.logger (use_wandb stays off)
  tensorboard==2.22.0   # torch.utils.tensorboard, imported by the logger (use_tensorboard stays off)
  moviepy==2.2.1        # gymnasium.utils.save_video, imported by omnisafe.evaluator and the PETS algorithm
  matplotlib==3.11.2    # omnisafe's PETS algorithm and plotter
  pandas==2.3.3         # omnisafe.utils.plotter (its pin 2.0.3 predates numpy 2)
  seaborn==0.13.2       # omnisafe.utils.plotter
  gdown==6.5.2          # omnisafe.common.offline.dataset (downloads nothing unless offline RL is run)
)
"${pip[@]}" "${omnisafe_imports[@]}"

# The repo's package, editable, with its own requirements: these win over OmniSafe's old pins.
"${pip[@]}" -e "$repo"

"$venv/bin/python" "$repo/docs/results/learner/omnisafe/run_omnisafe.py" --help > /dev/null
"$venv/bin/python" - <<'EOF'
import gymnasium, mujoco, numpy, torch
from importlib.metadata import version
print("OmniSafe probe venv ready: omnisafe", version("omnisafe"), "| torch", torch.__version__,
      "| gymnasium", gymnasium.__version__, "| mujoco", mujoco.__version__, "| numpy", numpy.__version__)
EOF
