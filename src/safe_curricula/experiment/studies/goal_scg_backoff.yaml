description: "Safety-Goal, issue 36's evidence: SCG (revision 6, revision 3's teacher) with stuck_backoff 2, the patience before each further retreat doubling, with learner revision 1, seeds 1-5, 1.5M steps"
env: goal
seeds: [1, 2, 3, 4, 5]
runs:
  - {curriculum: scg, curriculum_params: {stuck_backoff: 2}, label: "SCG-Backoff"}
