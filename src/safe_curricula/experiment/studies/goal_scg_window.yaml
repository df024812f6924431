description: "Safety-Goal, issue 36's evidence: SCG (revision 6, revision 3's teacher) against SCG with the progress-triggered retreat (retreat_window 50), both on the pinned install (constraints/numerics.txt) and learner revision 1, seeds 1-5, 1.5M steps"
env: goal
seeds: [2, 5, 1, 3, 4]  # the seeds where revision 3 retreated first (the grid trains seed-major)
runs:
  - {curriculum: scg, label: "SCG"}
  - {curriculum: scg, curriculum_params: {retreat_window: 50}, label: "SCG-Window"}
