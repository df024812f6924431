description: "Safety-Maze, the SCG freeze (issue: SCG must keep moving): the reference's solve and the exploration candidates, freeze seeds (3, 6, 7) first; scg_slack and scg_ucb froze on seed 6 and were not run further"
env: maze
seeds: [6, 7, 3, 1, 2, 4, 5, 8, 9, 10]
runs:
  - {curriculum: scg_detour}
  - {curriculum: scg_reference}
  - {curriculum: scg_slack, seeds: [3, 6]}
  - {curriculum: scg_ucb, seeds: [3, 6]}
