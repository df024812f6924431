description: "(Superseded: the committed runs were made as scg revision 4, which scg_frontier_fit reproduces bit for bit under new run names.) Safety-Goal, issue 36's evidence: SCG revision 4 (the retreat only when the learner is stuck, GP hyper-parameter fits around the frontier, coarser path refinement) with learner revision 1, seeds 1-5 (these are goal_main's SCG runs), 1.5M steps; revision 3's runs (made as scg_guarded_mean) are in docs/results/scg_r3/goal_runs"
env: goal
seeds: [1, 2, 3, 4, 5]
curricula: [scg_frontier_fit]
