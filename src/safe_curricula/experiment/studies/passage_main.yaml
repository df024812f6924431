description: "Safety-Passage (extra variant of the code): nine curricula with PPO-Lagrangian, 2M steps"
env: passage
seeds: [1, 2, 3, 4, 5]
curricula: [scg, currot, naive_safe_currot, currot4cost, default, spdl, plr, alp_gmm, goal_gan]
