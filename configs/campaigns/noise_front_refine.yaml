# Issue 24: noise_front.yaml (six flight seeds, mean) warm-started from the v4 front's knee, which passes
# tuner verify (configs/warm_starts/noise_front_v4_knee.params). Why: on the shared 2 cores a six-seed
# evaluation takes ~2.4 s, and a search from Ziegler-Nichols found its first flyable set only after ~1 800
# evaluations in v4; from a flyable start the budget goes to the front itself. The +15 % time bound stays
# ZN's (an absolute number: the constraint's "baseline" would be the warm start). README "Noise-aware tuning".
name: noise_front_refine
description: the noise front on six flight seeds, warm-started from the v4 front's verified knee
mission: ../missions/composite_train.yaml
search_space: ../search_spaces/noise_extended_v4.yaml
cost: ../cost.yaml
fixed_params: ../baselines/zn_paper_quad.params
wind: true
flight_seeds: [0, 1, 2, 3, 4, 5]   # why 6, and the mean: README "Noise-aware tuning" (measured scatter of lamax_max_dBA)
aggregate: mean
objectives: [mission_time, energy, lamax_max_dBA]
constraints:
  - completed
  - mission_time <= 152.78            # 1.15 x ZN's 132.85 s (mean over flight seeds 0-5): +15 % of ZN, not of the warm start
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
             baseline: ../baselines/zn_paper_quad.params}
