description: "Safety-Maze, the revised particle defaults (SCG and NaiveSafeCURROT revision 1, frontier slack) on the seeds maze_scg_progress leaves out; on seeds 3, 6, 7 scg_slack is scg revision 1"
env: maze
seeds: [1, 2, 4, 5, 8, 9, 10]
curricula: [scg, naive_safe_currot]
