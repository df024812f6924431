description: "Safety-Maze, issue 36's evidence: SCG (revision 6, revision 3's teacher) against SCG with the progress-triggered retreat (retreat_window 50: every 50 updates the particles outside the target box that came less than 10 % closer while the estimates' margin at them did not rise retreat), both on the pinned install (constraints/numerics.txt) and learner revision 1, on the seeds of revision 3's evidence (1-10 and 41-45), 2M steps"
env: maze
seeds: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 41, 42, 43, 44, 45]
runs:
  - {curriculum: scg, label: "SCG"}
  - {curriculum: scg, curriculum_params: {retreat_window: 50}, label: "SCG-Window"}
