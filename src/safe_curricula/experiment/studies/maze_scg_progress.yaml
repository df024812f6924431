description: "Safety-Maze, the SCG freeze (issue: SCG must keep moving): the reference's solve and the exploration candidates, freeze seeds (3, 6, 7) first; the committed runs (learner revision 0) were made under the names in brackets, and are labelled as those runs are in reports: the slack alone (scg_slack) and the optimistic return (scg_ucb) froze on seed 6 and were not run further; scg@1 with its slack unscaled (scg_detour) is scg revision 1 on the maze; scg@0 (scg_exact) is the committed pre-revision scg on seeds 1-8; the detours without the slack (scg_axes, session 5) froze on seed 3 and stopped after seed 5; scg@2 (scg_gated: detours, the slack only while stalled) on all seeds"
env: maze
seeds: [6, 7, 3, 1, 2, 4, 5, 8, 9, 10]
runs:
  - {curriculum: scg@1, curriculum_params: {frontier_slack: 0.5}, label: SCG-Detour}
  - {curriculum: scg_reference}
  - {curriculum: scg@0, curriculum_params: {frontier_slack: 0.5}, seeds: [3, 6], label: SCG-Slack}
  - {curriculum: scg@0, curriculum_params: {return_optimism: 1.0}, seeds: [3, 6], label: SCG-UCB}
  - {curriculum: scg@0, seeds: [9, 10], label: SCG-Exact}
  - {curriculum: scg@0, curriculum_params: {path_candidates: axes}, seeds: [6, 7, 3, 1, 2, 4, 5], label: SCG-Axes}
  - {curriculum: scg@2, label: SCG-Gated}
