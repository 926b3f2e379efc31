# Issue 25: the noise front (noise_front.yaml, issue 15) on the m300 preset (configs/vehicles/m300.yaml),
# the same campaign but for the vehicle, its Ziegler-Nichols baseline (../baselines/zn_m300.params)
# and the noise-extended space around it (../search_spaces/noise_extended_m300.yaml), warm-started on a
# flight-ready gain set (tune_m300's GWO best: from the unflyable ZN gains no point met `flyable`).
# Issue 15's front: NSGA-II over the gains and PX4's flight-shaping parameters
# (configs/search_spaces/noise_extended_m300.yaml), three objectives minimised on the composite
# training mission in Dryden turbulence: mission time (s), energy (J) and the loudest pass
# heard on the ground, the max over receivers of LAFmax (dBA; receivers within 20 m of
# take-off and landing left out, configs/acoustics.yaml). Hard constraints: the mission is
# completed, and no slower than +15 % of the Ziegler-Nichols baseline (its training time, flown
# on the same seeds), and flyable (the readiness constraint: the quick check's margins and rate steps, nominal and on extra_delay / motor_tau_x1.5). Every candidate flies the same two turbulence realisations (robust scoring,
# mean over them); the acceptance re-flies the chosen point on the unseen mission and on
# seeds never used here: benchmarks/bench_noise_front.py logs/<run> (paper_quad's).
# Pick a point: tuner pick logs/<run> --min lamax_max_dBA --max mission_time=SECONDS --out FILE.params
name: noise_front_m300
description: m300, 3-objective NSGA-II front (mission time, energy, max receiver LAmax), extended space, turbulence
mission: ../missions/composite_train.yaml
search_space: ../search_spaces/noise_extended_m300.yaml
vehicle: m300
cost: ../cost.yaml
fixed_params: ../baselines/zn_m300.params
wind: true
flight_seeds: [0, 1]
aggregate: mean
objectives: [mission_time, energy, lamax_max_dBA]
constraints:
  - completed
  - mission_time <= 153.33   # 1.15 x Ziegler-Nichols' 133.33 s here (zn_m300.params, seeds 0 and 1: the 2 007-evaluation
                             # run's #0); not '* baseline': the warm start is the flyable GWO set (see the search space)
  - flyable                   # the quick margin check (tuner/verify/quick.py): GM/PM and rate-step overshoot met, nominal and perturbed
seed: 42
optimizer: nsga2
optimizer_options:
  nsga2: {population: 40}
budget: {evaluations: 2000}
backend: local
workers: 2
# After the search (tuner/campaign/readiness.py, tuner/campaign/validation.py): the best sets in order of merit are
# checked with `tuner verify` until one passes (that one is best.params), and every recommended set
# is flown against the Ziegler-Nichols baseline on the unseen mission on 10 held-out seeds.
verify: {candidates: 5}
validation: {mission: ../missions/unseen_test.yaml, seeds: {first: 1000, count: 10},
             baseline: ../baselines/zn_m300.params}
