# The demo campaign (configs/campaigns/demo.yaml) on the x500 preset: GWO, 12 wolves x 50 generations =
# 600 flights of the composite mission in Dryden turbulence, warm-started on the preset's own
# Ziegler-Nichols gains (make baselines), inside its tight search space with PX4's gyro filter cutoffs
# (tight_x500_filters.yaml: without them no set of the space passed tuner verify's inertia -30 % phase
# margin); then readiness and
# held-out validation against that baseline on unseen_test. 144 flights left the search's
# best short of its readiness constraint (quick-check deficit > 0); since the experiments start from the
# converged hover (higher perturbed-vehicle step overshoot) 300 flights end NO FLYABLE SET (the five best fail
# motor_tau_x1.5's rate-step overshoot, 30 % > 25) and 600 find #590, which passes: 600.
name: tune_x500
description: GWO on the x500 preset, warm start from its ZN baseline, turbulence
vehicle: x500
mission: ../missions/composite_train.yaml
search_space: ../search_spaces/tight_x500_filters.yaml
cost: ../cost.yaml
fixed_params: ../baselines/zn_x500.params
wind: true
flight_seed: 0
seed: 42
optimizer: gwo
optimizer_options:
  gwo: {population: 12}
budget: {evaluations: 600}
backend: mavlink
workers: 2
verify: {candidates: 5}
validation: {mission: ../missions/unseen_test.yaml, seeds: {first: 1000, count: 10},
             baseline: ../baselines/zn_x500.params}
