description: "Safety-Maze main comparison: all ten curricula with PPO-Lagrangian, 2M steps (Fig. 4 top row, Table 1)"
env: maze
seeds: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]
curricula: [scg, currot, naive_safe_currot, currot4cost, default, spdl, plr, alp_gmm, goal_gan, uniform]
