description: "Safety-Goal, issue 25's evidence: SCG revision 2 (scg@2; the committed runs were made as scg, revision 2 then) against the candidate scg_guarded (robust GP targets, the retreat, GP fits on 100 points: scg@3 with gp_robust_mode targets) and scg_guarded_mean (scg@3: the same, with the compression feeding only the GP hyper-parameter steps), the runs made under those two names, with learner revision 1, seeds 1-5, 1.5M steps"
env: goal
seeds: [1, 2, 3, 4, 5]
runs:
  - {curriculum: scg@2, label: "SCG r2"}
  - {curriculum: scg@3, curriculum_params: {gp_robust_mode: targets}, made_as: scg_guarded, label: "SCG-Guarded"}
  - {curriculum: scg@3, made_as: scg_guarded_mean, label: "SCG-GuardedMean"}
