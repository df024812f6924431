description: "Safety-Maze, NaiveSafeCURROT revision 1 (detours and frontier slack), its freeze seeds first (SCG revision 1 on the maze is scg_detour in maze_scg_progress)"
env: maze
seeds: [3, 4, 5, 6, 8, 1, 2, 7, 9, 10]
curricula: [naive_safe_currot]
