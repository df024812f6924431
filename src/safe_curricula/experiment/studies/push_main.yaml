description: "Safety-Push main comparison: nine curricula with PPO-Lagrangian, 3M steps, consecutive seeds 1-5 (Fig. 4 bottom row)"
env: push
seeds: [1, 2, 3, 4, 5]
curricula: [scg, currot, naive_safe_currot, currot4cost, default, spdl, plr, alp_gmm, goal_gan]
