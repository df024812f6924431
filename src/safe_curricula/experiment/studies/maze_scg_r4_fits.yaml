description: "Safety-Maze, issue 36: which revision-4 change raises SCG's early CV regret. SCG revision 4 (scg@4) with its GP hyper-parameter points strided through the buffers as in revision 3 (gp_fit_subset: strided), so that it differs from revision 3 by the patient retreat and the coarser path refinement only, learner revision 1, seeds 1-3, 2M steps; compare with maze_scg_r4 and revision 3's evidence on the same seeds"
env: maze
seeds: [1, 2, 3]
runs:
  - {curriculum: scg@4, label: "SCG r4, strided fits", curriculum_params: {gp_fit_subset: strided}}
