# Extended search space for noise-aware tuning on the m300 preset (issue 25), built as
# noise_extended.yaml is for paper_quad: the 12 gains with the tight bounds of tight_m300.yaml
# (the Ziegler-Nichols gains of ../baselines/zn_m300.params / 3 .. x 3, clipped to PX4's limits;
# MC_ROLLRATE_D's upper 0.0099 as MC_YAWRATE_D's: float32(0.01) is above PX4's hard limit), plus the
# same yaw gains, rate integrator limits and PX4 flight-shaping bounds as noise_extended.yaml.
# Those bounds hold for this vehicle (configs/vehicles/m300.yaml) too:
# - speeds up to the paper's mission limits, 50 km/h horizontally (MPC_XY_VEL_MAX 13.89, below the
#   M300's 17 m/s, which the warm start therefore lowers to 13.89: the cruise, 5 m/s, is what binds
#   on the composite mission) and 20 km/h up / PX4's 4 m/s auto descent;
# - horizontal acceleration up to g tan(30 deg) = 5.7 m/s^2 (the preset's 30-deg tilt), tilt 20..45 deg;
#   vertical acceleration within the thrust range (hover 0.453 of full thrust, thrust/weight 2.14:
#   up to ~11 m/s^2 up);
# - roll and pitch alike, as the paper ties them (integrator limits too).
# Warm start: a flight-ready gain set and PX4's defaults for the flight shaping. The Ziegler-Nichols
# gains of ../baselines/zn_m300.params are not flyable on this vehicle (quick check deficit 15.5;
# tuner verify: rate PM 20 deg, attitude GM 3 dB), and from them a 2 007-evaluation run found no point
# that passes the readiness constraint (least deficit 2.9; 40 % of the space's random points hold a
# horizontal limit cycle in hover). The gains are the GWO best (#296) of
# `tuner run --config ../campaigns/tune_m300.yaml --backend local` (MC_ROLLRATE_D clipped to this
# space's 0.0099), which passes all 154 criteria of `tuner verify --vehicle m300`. The campaign's
# time constraint stays relative to Ziegler-Nichols (an absolute bound, ../campaigns/noise_front_m300.yaml).
parameters:
  MPC_XY_P: {lower: 0.248183, upper: 2}
  MPC_Z_P: {lower: 0.5, upper: 1.5}
  MPC_XY_VEL_P_ACC: {lower: 1.21089, upper: 5}
  MPC_XY_VEL_I_ACC: {lower: 1.95726, upper: 17.6153}
  MPC_XY_VEL_D_ACC: {lower: 0.187284, upper: 1.68556}
  MPC_Z_VEL_P_ACC: {lower: 5, upper: 15}
  MPC_Z_VEL_I_ACC: {lower: 1, upper: 3}
  MPC_Z_VEL_D_ACC: {lower: 0.527925, upper: 2}
  MC_ROLL_P: {lower: 0.844461, upper: 7.60015}
  MC_ROLLRATE_P: {lower: 0.05, upper: 0.45}
  MC_ROLLRATE_I: {lower: 0.206445, upper: 1.85801}
  MC_ROLLRATE_D: {lower: 0.00302744, upper: 0.0099}
  MC_YAW_P: {lower: 1, upper: 5}
  MC_YAWRATE_P: {lower: 0.05, upper: 0.6}
  MC_YAWRATE_I: {lower: 0, upper: 2}
  MC_YAWRATE_D: {lower: 0, upper: 0.0099}   # float32(0.01) is above PX4's hard limit
  MC_RR_INT_LIM: {lower: 0.05, upper: 1}
  MC_YR_INT_LIM: {lower: 0.05, upper: 1}
  MPC_XY_CRUISE: {lower: 3, upper: 12}
  MPC_XY_VEL_MAX: {lower: 8, upper: 13.89}
  MPC_Z_V_AUTO_UP: {lower: 1, upper: 5.56}
  MPC_Z_V_AUTO_DN: {lower: 1, upper: 4}
  MPC_ACC_HOR: {lower: 2, upper: 5.5}
  MPC_ACC_UP_MAX: {lower: 2, upper: 8}
  MPC_ACC_DOWN_MAX: {lower: 2, upper: 6}
  MPC_JERK_AUTO: {lower: 1, upper: 20}
  MPC_TILTMAX_AIR: {lower: 20, upper: 45}
  MPC_XY_TRAJ_P: {lower: 0.1, upper: 1}
  MPC_YAWRAUTO_MAX: {lower: 10, upper: 120}
tied:
  MC_PITCH_P: MC_ROLL_P
  MC_PITCHRATE_P: MC_ROLLRATE_P
  MC_PITCHRATE_I: MC_ROLLRATE_I
  MC_PITCHRATE_D: MC_ROLLRATE_D
  MC_PR_INT_LIM: MC_RR_INT_LIM
warm_start:
  MPC_XY_P: 0.2511299
  MPC_Z_P: 0.8035762
  MPC_XY_VEL_P_ACC: 1.9280639
  MPC_XY_VEL_I_ACC: 3.3492715
  MPC_XY_VEL_D_ACC: 1.68556
  MPC_Z_VEL_P_ACC: 5.340087
  MPC_Z_VEL_I_ACC: 1.9332379
  MPC_Z_VEL_D_ACC: 0.7008608
  MC_ROLL_P: 1.4165438
  MC_ROLLRATE_P: 0.2149671
  MC_ROLLRATE_I: 0.26480207
  MC_ROLLRATE_D: 0.0099
  MC_YAW_P: 2.8
  MC_YAWRATE_P: 0.2
  MC_YAWRATE_I: 0.1
  MC_YAWRATE_D: 0.0
  MC_RR_INT_LIM: 0.3
  MC_YR_INT_LIM: 0.3
  MPC_XY_CRUISE: 5.0
  MPC_XY_VEL_MAX: 13.89
  MPC_Z_V_AUTO_UP: 5.56
  MPC_Z_V_AUTO_DN: 4.0
  MPC_ACC_HOR: 3.0
  MPC_ACC_UP_MAX: 4.0
  MPC_ACC_DOWN_MAX: 3.0
  MPC_JERK_AUTO: 4.0
  MPC_TILTMAX_AIR: 30.0
  MPC_XY_TRAJ_P: 0.5
  MPC_YAWRAUTO_MAX: 60.0
