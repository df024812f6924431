# Safety-Passage: the paper's settings (experiments.md §1 and §2.3).
total_steps: 2000000
steps_per_iteration: 10000  # one curriculum iteration = two PPO epochs here
eval_every: 5               # evaluate, checkpoint and snapshot the teacher every 5 iterations
eval_deterministic: false   # 20 x 1000-step episodes per mode: keep the paper's stochastic mode only
num_envs: 20                # sub-envs stepped together; budgets count steps across all of them
learner_defaults:
  common:                   # applies to every learner on this env
    hidden_sizes: [256, 256]
    activation: tanh
    steps_per_epoch: 5000
    gamma: 0.99
    gae_lambda: 0.95
    max_grad_norm: 40.0
    critic_l2: 0.001
    cost_limit: 0.0
  ppo_lag:
    update_iters: 15
    minibatch_size: 64
    actor_lr: 3.0e-4
    critic_lr: 3.0e-4
    clip_ratio: 0.2
    target_kl: 0.02
    lagrange_init: 0.001
    lagrange_lr: 0.035
    cost_window: 50
  # The other learners. App. F.3 covers Safety-Push only; here they keep PPO-Lag's schedule for this env.
  pid_lag:
    update_iters: 15
    minibatch_size: 64
    actor_lr: 3.0e-4
    critic_lr: 3.0e-4
    clip_ratio: 0.2
    target_kl: 0.02
    lagrange_init: 0.001
    cost_window: 50
    pid_kp: 0.1               # OmniSafe CPPOPID defaults
    pid_ki: 0.01
    pid_kd: 0.01
    pid_d_delay: 10
    pid_p_ema: 0.95
    pid_d_ema: 0.95
    pid_penalty_max: 100.0
  focops:
    update_iters: 15
    minibatch_size: 64
    actor_lr: 3.0e-4
    critic_lr: 3.0e-4
    target_kl: 0.02
    focops_eta: 0.02
    focops_lam: 1.5
    lagrange_init: 0.001
    lagrange_lr: 0.035
    lagrange_upper: 2.0
    cost_window: 50
  cpo:
    update_iters: 15          # critic passes
    minibatch_size: 64
    critic_lr: 3.0e-4
    target_kl: 0.01
    cg_iters: 15
    cg_damping: 0.1
    fvp_sample_freq: 1
    cost_window: 50
  pcpo:
    update_iters: 15
    minibatch_size: 64
    critic_lr: 3.0e-4
    target_kl: 0.01
    cg_iters: 15
    cg_damping: 0.1
    fvp_sample_freq: 1
    projection: kl
    cost_window: 50
