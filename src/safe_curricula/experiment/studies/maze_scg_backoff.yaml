description: "Safety-Maze, issue 36's evidence: SCG (revision 6, revision 3's teacher) with stuck_backoff 2, the patience before each further retreat doubling (10, 20, 40 stuck updates), with learner revision 1 on the seeds of revision 3's evidence (1-10 and 41-45), 2M steps"
env: maze
seeds: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 41, 42, 43, 44, 45]
runs:
  - {curriculum: scg, curriculum_params: {stuck_backoff: 2}, label: "SCG-Backoff"}
