description: "Safety-Goal, issue 25's evidence: SCG revision 2 (the committed runs were made as scg, revision 2 then; scg_gated runs the same configuration) against scg_guarded (robust GP targets, the retreat, GP fits on 100 points) and scg_guarded_mean (now scg revision 3: the same, with the compression feeding only the GP hyper-parameter steps), with learner revision 1, seeds 1-5, 1.5M steps"
env: goal
seeds: [1, 2, 3, 4, 5]
runs:
  - {curriculum: scg_gated, label: "SCG r2"}
  - {curriculum: scg_guarded, label: "SCG-Guarded"}
  - {curriculum: scg_guarded_mean, label: "SCG-GuardedMean"}
