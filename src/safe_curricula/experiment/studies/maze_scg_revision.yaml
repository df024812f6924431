description: "Safety-Maze, the revised particle defaults (revision 1: detours and frontier slack): SCG on the seeds maze_scg_progress leaves out (on seeds 3, 6, 7 scg_detour is scg revision 1), NaiveSafeCURROT on all ten, its freeze seeds first"
env: maze
seeds: [8, 4, 5, 1, 2, 3, 6, 9, 10, 7]
runs:
  - {curriculum: scg, seeds: [8, 4, 5, 1, 2, 9, 10]}
  - {curriculum: naive_safe_currot}
