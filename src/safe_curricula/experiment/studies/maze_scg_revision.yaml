description: "Safety-Maze, NaiveSafeCURROT (its committed runs, learner revision 0, are revision 1: naive_safe_currot@1, detours and frontier slack; the entry runs the current revision), its freeze seeds first (SCG revision 1 on the maze is in maze_scg_progress); the candidate naive_safe_currot_gated (session 5; naive_safe_currot@1 with slack_stall_window 10) tries SCG revision 2's stall-gated slack, freeze seeds first"
env: maze
seeds: [3, 4, 5, 6, 8, 1, 2, 7, 9, 10]
runs:
  - {curriculum: naive_safe_currot}
  - {curriculum: naive_safe_currot@1, curriculum_params: {slack_stall_window: 10}, label: NSCRT-Gated}
