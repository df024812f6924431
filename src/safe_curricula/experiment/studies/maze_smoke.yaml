description: "A small Safety-Maze grid to try the machinery: 3 curricula x 2 seeds at 100k steps"
env: maze
seeds: [1, 2]
overrides: {total_steps: 100000}
curricula: [scg, currot, default]
