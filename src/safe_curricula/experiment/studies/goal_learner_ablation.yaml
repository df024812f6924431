description: "Safety-Goal, DEFAULT, 1.5M steps: learner revision 0 -> OmniSafe's PPOLag one change at a time (weight init, J_c window 50, staggered sub-envs), all three (revision 1), and all three with the paper's single env. Revision 0 itself is the committed goal_main DEFAULT runs; these runs were made as ppo_lag_r0, the old name of ppo_lag@0."
env: goal
seeds: [1, 2, 3, 4, 5]
runs:
  - {curriculum: default, learner: ppo_lag@0, made_as: ppo_lag_r0, learner_params: {weight_init: omnisafe}, label: "r0 + OmniSafe init"}
  - {curriculum: default, learner: ppo_lag@0, made_as: ppo_lag_r0, learner_params: {cost_window: 50}, label: "r0 + window 50"}
  - {curriculum: default, learner: ppo_lag@0, made_as: ppo_lag_r0, learner_params: {stagger_starts: true}, label: "r0 + staggered"}
  - {curriculum: default, learner: ppo_lag, label: "r1 (all three)"}
  - {curriculum: default, learner: ppo_lag, num_envs: 1, label: "r1, 1 env"}
