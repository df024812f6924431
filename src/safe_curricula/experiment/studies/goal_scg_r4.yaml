description: "Safety-Goal, issue 36's evidence: SCG revision 4 (scg@4: the retreat only when the learner is stuck, GP hyper-parameter fits around the frontier, coarser path refinement) with learner revision 1, seeds 1-5 (these are goal_main's SCG runs), 1.5M steps; revision 3's runs (scg@3, made as scg_guarded_mean) are in docs/results/scg_r3/goal_runs"
env: goal
seeds: [1, 2, 3, 4, 5]
curricula: [scg@4]
