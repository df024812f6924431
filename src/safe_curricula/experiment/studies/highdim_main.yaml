description: "Safety-Maze family (issue 37): SCG, CURROT, NaiveSafeCURROT and DEFAULT at context dimensions 3, 5, 9 and 17 (highdim_d<d>), PPO-Lagrangian, the maze's 2M steps"
# One study over four envs: each run entry names its env (a run entry overrides the study's env),
# so `grid highdim_main --status` shows one row per env and method. The curricula take the maze's
# settings at every d, eps scaled with the context box (safe_curricula.envs.maze).
env: highdim_d3
seeds: [1, 2, 3, 4, 5]
runs:
  - {env: highdim_d3, curriculum: scg}
  - {env: highdim_d3, curriculum: currot}
  - {env: highdim_d3, curriculum: naive_safe_currot}
  - {env: highdim_d3, curriculum: default}
  - {env: highdim_d5, curriculum: scg}
  - {env: highdim_d5, curriculum: currot}
  - {env: highdim_d5, curriculum: naive_safe_currot}
  - {env: highdim_d5, curriculum: default}
  - {env: highdim_d9, curriculum: scg}
  - {env: highdim_d9, curriculum: currot}
  - {env: highdim_d9, curriculum: naive_safe_currot}
  - {env: highdim_d9, curriculum: default}
  - {env: highdim_d17, curriculum: scg}
  - {env: highdim_d17, curriculum: currot}
  - {env: highdim_d17, curriculum: naive_safe_currot}
  - {env: highdim_d17, curriculum: default}
