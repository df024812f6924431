description: "Safety-Push learner comparison: SCG + PPO-Lagrangian vs DEFAULT with PPO-Lag, CPO, PCPO, FOCOPS (App. F.3, Fig. 14), plus PID-Lagrangian"
env: push
seeds: [1, 2, 3, 4, 5]
runs:
  - {curriculum: scg, learner: ppo_lag, label: "SCG + PPO-Lag"}
  - {curriculum: default, learner: ppo_lag, label: "PPO-Lag"}
  - {curriculum: default, learner: cpo, label: "CPO"}
  - {curriculum: default, learner: pcpo, label: "PCPO"}
  - {curriculum: default, learner: focops, label: "FOCOPS"}
  - {curriculum: default, learner: pid_lag, label: "PID-Lag"}
