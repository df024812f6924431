description: "Safety-Push ablation of SCG: NoAnn, NoPP, NoPS, NoPPPS against the full method (Fig. 6, §6.1)"
env: push
seeds: [1, 2, 3, 4, 5]
curricula: [scg, scg_noann, scg_nopp, scg_nops, scg_noppps, currot]
