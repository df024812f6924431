description: "Safety-Goal, issue 36's evidence: SCG revision 5 (revision 3 plus the retreat only when the learner is stuck) with learner revision 1, seeds 1-5 (these are goal_main's SCG runs), 1.5M steps; revision 3's runs (scg@3, made as scg_guarded_mean) are in docs/results/scg_r3/goal_runs, revision 4's (scg@4, made as scg) in docs/results/goal/runs"
env: goal
seeds: [1, 2, 3, 4, 5]
curricula: [scg@5]
