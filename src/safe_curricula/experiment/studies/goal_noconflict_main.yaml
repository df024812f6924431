description: "Safety-Goal-NoConflict control (hazard off the short route): nine curricula, 1.5M steps"
env: goal_noconflict
seeds: [1, 2, 3, 4, 5]
curricula: [scg, currot, naive_safe_currot, currot4cost, default, spdl, plr, alp_gmm, goal_gan]
