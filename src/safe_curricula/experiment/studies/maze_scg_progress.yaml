description: "Safety-Maze, the SCG freeze (issue: SCG must keep moving): the reference's solve and the exploration candidates, freeze seeds (3, 6, 7) first; scg_slack and scg_ucb froze on seed 6 and were not run further; scg_detour is scg revision 1 on the maze; scg_exact is the committed pre-revision scg on seeds 1-8; scg_axes (session 5: detours without the slack) froze on seed 3 and stopped after seed 5; scg_gated (detours, the slack only while stalled) on all seeds"
env: maze
seeds: [6, 7, 3, 1, 2, 4, 5, 8, 9, 10]
runs:
  - {curriculum: scg_detour}
  - {curriculum: scg_reference}
  - {curriculum: scg_slack, seeds: [3, 6]}
  - {curriculum: scg_ucb, seeds: [3, 6]}
  - {curriculum: scg_exact, seeds: [9, 10]}
  - {curriculum: scg_axes, seeds: [6, 7, 3, 1, 2, 4, 5]}
  - {curriculum: scg_gated}
