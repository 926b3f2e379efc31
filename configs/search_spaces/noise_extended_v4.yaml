# configs/search_spaces/noise_extended.yaml's bounds and ties, unchanged (tests/test_noise_front_refine.py checks
# that they are the same), warm-started from the noise front v4's verified knee instead of Ziegler-Nichols:
# the space of configs/campaigns/noise_front_refine.yaml.
parameters:
  MPC_XY_P: {lower: 0.666667, upper: 2}
  MPC_Z_P: {lower: 0.5, upper: 1.5}
  MPC_XY_VEL_P_ACC: {lower: 1.66667, upper: 5}
  MPC_XY_VEL_I_ACC: {lower: 13.2901, upper: 60}
  MPC_XY_VEL_D_ACC: {lower: 0.172, upper: 1.548}
  MPC_Z_VEL_P_ACC: {lower: 5, upper: 15}
  MPC_Z_VEL_I_ACC: {lower: 1, upper: 3}
  MPC_Z_VEL_D_ACC: {lower: 0.520397, upper: 2}
  MC_ROLL_P: {lower: 4, upper: 12}
  MC_ROLLRATE_P: {lower: 0.05, upper: 0.45}
  MC_ROLLRATE_I: {lower: 1.05618, upper: 9.5056}
  MC_ROLLRATE_D: {lower: 0.000591756, upper: 0.00532581}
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
warm_start: ../warm_starts/noise_front_v4_knee.params
