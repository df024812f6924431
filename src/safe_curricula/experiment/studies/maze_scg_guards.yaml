description: "Safety-Maze, issue 25's evidence: SCG revision 2 (the committed runs were made as scg, revision 2 then; scg_gated runs the same configuration) against scg_guarded (robust GP targets, the retreat, GP fits on 100 points) and scg_guarded_mean (now scg revision 3: the same, with the compression feeding only the GP hyper-parameter steps), with learner revision 1, on the study's seeds 1-10 and on five seeds no study had used (41-45, chosen before any run on them), 2M steps"
env: maze
seeds: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 41, 42, 43, 44, 45]
runs:
  - {curriculum: scg_gated, label: "SCG r2"}
  - {curriculum: scg_guarded, label: "SCG-Guarded"}
  - {curriculum: scg_guarded_mean, label: "SCG-GuardedMean"}
