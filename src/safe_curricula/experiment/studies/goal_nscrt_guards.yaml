description: "Safety-Goal, issue 25: NaiveSafeCURROT revision 2 (the guards of SCG revision 3: the compression feeding only the GP hyper-parameter steps, the retreat) against revision 1 (its runs made as naive_safe_currot_detour), with learner revision 1, seeds 1-5, 1.5M steps"
env: goal
seeds: [1, 2, 3, 4, 5]
runs:
  - {curriculum: naive_safe_currot@2, label: "NSCRT r2"}
  - {curriculum: naive_safe_currot@1, made_as: naive_safe_currot_detour, label: "NSCRT r1"}
