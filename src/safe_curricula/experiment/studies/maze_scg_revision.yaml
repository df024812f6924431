description: "Safety-Maze, NaiveSafeCURROT revision 1 (detours and frontier slack), its freeze seeds first (SCG revision 1 on the maze is scg_detour in maze_scg_progress); naive_safe_currot_gated (session 5) tries SCG revision 2's stall-gated slack, freeze seeds first"
env: maze
seeds: [3, 4, 5, 6, 8, 1, 2, 7, 9, 10]
runs:
  - {curriculum: naive_safe_currot}
  - {curriculum: naive_safe_currot_gated}
