# The paper's study at a budget that runs in about 5 minutes on 2 cores:
# `tuner study --config configs/studies/quick.yaml`. Every table and figure of the full
# study, at 1 % of the paper's budgets (60 / 30 / 30 evaluations), 2 seeds, 3 unseen seeds.
base: paper.yaml
name: quick
seeds: 2
scale: 0.01
optimizer_options:      # populations small enough for several generations in 30 evaluations
  gwo: {population: 10}
  pso: {population: 10}
  ga: {population: 10}
  bo: {fit_every: 20, acq_candidates: 256}
generalisation:
  test_case: testcase3_warm_turbulence
  mission: ../missions/unseen_test.yaml
  baseline: ../baselines/zn_paper_quad.params
  compare: gwo
  unseen_seeds: {first: 1000, count: 3}
