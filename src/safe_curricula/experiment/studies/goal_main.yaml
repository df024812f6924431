description: "Safety-Goal main comparison: nine curricula with PPO-Lagrangian, 1.5M steps (Fig. 4 middle row)"
env: goal
seeds: [1, 2, 3, 4, 5]
curricula: [scg, currot, naive_safe_currot, currot4cost, default, spdl, plr, alp_gmm, goal_gan]
