"""`import safe_curricula` registers every env id with Gymnasium and imports neither JAX nor MuJoCo."""

import json
import subprocess
import sys

HEAVY = ("jax", "flax", "optax", "mujoco", "torch", "scipy", "safe_curricula.envs.maze", "safe_curricula.envs.car.tasks")

PROBE = """
import json, sys
import safe_curricula
import gymnasium as gym
loaded = [name for name in {heavy!r} if name in sys.modules]
ids = sorted(env_id for env_id in gym.registry if env_id.startswith("safe_curricula/"))
shapes = {{}}
for env_id in ids:
    env = gym.make(env_id)
    obs, _ = env.reset(seed=0)
    shapes[env_id] = list(obs.shape)
    env.close()
print(json.dumps({{"loaded_on_import": loaded, "shapes": shapes}}))
"""


def test_import_registers_every_env_id_and_loads_nothing_heavy():
    out = subprocess.run([sys.executable, "-c", PROBE.format(heavy=HEAVY)], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    result = json.loads(out.stdout)
    assert result["loaded_on_import"] == []
    assert result["shapes"] == {
        "safe_curricula/SafetyCarGoal-v0": [75],
        "safe_curricula/SafetyCarGoalNoconflict-v0": [75],
        "safe_curricula/SafetyCarPassage-v0": [75],
        "safe_curricula/SafetyCarPush-v0": [91],
        "safe_curricula/SafetyMaze-v0": [5],
        "safe_curricula/SafetyMazeHighDim-v0": [33],
    }
