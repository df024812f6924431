description: "Safety-Push sensitivity of SCG to alpha, K_ann and D-tilde, one knob at a time (App. F.3, §6.2)"
env: push
seeds: [1, 2, 3, 4, 5]
runs:
  - {curriculum: scg, label: "SCG (default)"}
  - {curriculum: currot, label: "CURROT"}
  - {curriculum: scg, label: "SCG alpha=0.5", curriculum_params: {alpha: 0.5}}
  - {curriculum: scg, label: "SCG alpha=0.875", curriculum_params: {alpha: 0.875}}
  - {curriculum: scg, label: "SCG alpha=1.0", curriculum_params: {alpha: 1.0}}
  - {curriculum: scg, label: "SCG K_ann=5", curriculum_params: {cost_annealing_steps: 5, return_annealing_steps: 5}}
  - {curriculum: scg, label: "SCG K_ann=20", curriculum_params: {cost_annealing_steps: 20, return_annealing_steps: 20}}
  - {curriculum: scg, label: "SCG D~=0.5", curriculum_params: {delta_c: 0.5}}
  - {curriculum: scg, label: "SCG D~=2.0", curriculum_params: {delta_c: 2.0}}
