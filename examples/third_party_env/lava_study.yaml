description: DEFAULT vs SCG on the Lava Corridor, a third-party env found by its entry point
env: lava_corridor
seeds: [1, 2]
overrides:
  total_steps: 60000
  num_envs: 4
  steps_per_iteration: 2000
  eval_every: 5
  learner_params: {steps_per_epoch: 2000}
curricula: [default, scg]
