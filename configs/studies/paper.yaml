# The paper's Results section (Vaiuso et al.) as one study: `tuner study --config configs/studies/paper.yaml`.
# Three test cases x seven optimizers x seeds, one campaign each at the paper's budget, then the
# best test-case-3 gains and the Ziegler-Nichols baseline flown on the unseen test mission.
name: paper
description: the paper's three test cases, seven optimizers, its budgets; generalisation on the unseen mission
test_cases:
  # Sec. Optimization performance (1): a fixed budget of 6 000 evaluations.
  testcase1_wide: {campaign: ../campaigns/testcase1_wide.yaml, budget: 6000}
  # (2) and (3): 14 h per method in the paper; the public implementation's 3 000 evaluations.
  testcase2_warm: {campaign: ../campaigns/testcase2_warm.yaml, budget: 3000}
  testcase3_warm_turbulence: {campaign: ../campaigns/testcase3_warm_turbulence.yaml, budget: 3000}
optimizers: [gwo, pso, ga, bo, sac, td3, cmaes]
seeds: 3
first_seed: 42          # the public implementation's seed
scale: 1.0
backend: local
workers: 2              # campaigns side by side (one per core here)
optimizer_options:      # over the test cases' own
  # A 0.2-s flight would make a refit and a gradient search per ask BO's whole cost (Table avg_time):
  # hyperparameters refitted every 60th ask (a refit, ~1.1-1.4 s at 3000 told, was most of its cost;
  # every 40th measured 75-101 % of a bare evaluation once evaluations got cheaper, every 60th 64 %
  # against 75 % in the same run: benchmarks/bench_study.py), the acquisition maximised over 256 Sobol points.
  bo: {fit_every: 60, acq_candidates: 256}
generalisation:
  test_case: testcase3_warm_turbulence
  mission: ../missions/unseen_test.yaml
  baseline: ../baselines/zn_paper_quad.params
  compare: gwo          # the paper's Tables ablations and acoust_energy: ZN vs GWO
  unseen_seeds: {first: 1000, count: 10}
references:
  best_cost:
    source: Table performance_table (tab:performance_table)
    testcase1_wide: {gwo: 271.9, pso: 531.8, ga: 420.8, sac: 1044.7, td3: 950.7, bo: 389.6}
    testcase2_warm: {gwo: 167.6, pso: 170.4, ga: 177.5, sac: 196.6, td3: 218.2, bo: 210.2}
    testcase3_warm_turbulence: {gwo: 159.1, pso: 162.9, ga: 175.9, sac: 226.5, td3: 209.0, bo: 183.1}
  baseline_cost: {value: 218.2, source: "Sec. Results: the Ziegler-Nichols baseline, composite mission, no turbulence"}
  time_per_iteration:
    source: Table avg_time (tab:avg_time)
    bare_simulation_s: 15.0
    gwo: {s: 17.04, overhead_pct: 13.6}
    pso: {s: 17.37, overhead_pct: 15.8}
    ga: {s: 17.66, overhead_pct: 17.7}
    sac: {s: 17.95, overhead_pct: 19.6}
    td3: {s: 22.56, overhead_pct: 50.4}
    bo: {s: 34.39, overhead_pct: 102.6}
  unseen_decomposition:   # [baseline, optimized, change %]
    source: Table ablations (tab:ablations)
    total: [289.59, 165.93, -42.7]
    mission_time: [64.62, 55.79, -13.6]
    attitude_oscillation: [119.23, 26.47, -77.8]
    overshoot: [35.34, 34.46, -2.5]
    power: [34.52, 25.65, -25.7]
    noise: [34.03, 21.79, -35.9]
  indicators:             # [baseline, optimized, change dB or %]
    source: Table acoust_energy (tab:acoust_energy)
    avg_spl_receivers_dB: [46.11, 41.95, -4.16]
    swl_mean_dB: [86.94, 82.89, -4.05]
    mean_power_W: [426.57, 363.62, -14.8]
