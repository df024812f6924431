description: "Safety-Maze, the SCG freeze (issue: SCG must keep moving): the reference's solve and the exploration candidates, freeze seeds first"
env: maze
seeds: [3, 6, 7, 1, 2, 4, 5, 8, 9, 10]
curricula: [scg_reference, scg_slack, scg_ucb]
