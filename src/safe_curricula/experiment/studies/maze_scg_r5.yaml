description: "Safety-Maze, issue 36's evidence: SCG revision 5 (revision 3 plus the retreat only when the learner is stuck) with learner revision 1, on the main study's seeds 1-10 (these are maze_main's SCG runs) and on the five seeds revision 3's evidence added (41-45), 2M steps; revision 3's runs (scg@3, made as scg_guarded_mean) are in docs/results/scg_r3/maze_runs, revision 4's (scg@4, made as scg) in docs/results/maze/runs"
env: maze
seeds: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 41, 42, 43, 44, 45]
curricula: [scg@5]
