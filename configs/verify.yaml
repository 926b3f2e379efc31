# Flight-readiness criteria of `tuner verify` (what an engineer checks before flashing a gain set).
# PX4-like defaults: gain margin >= 6 dB and phase margin >= 45 deg at each loop break (the
# MIL-F-9490 figures PX4's autotuner designs for), no limit cycle, step overshoot <= 25 %.
# Override any key with `tuner verify --criteria FILE` (a file with only the keys that change),
# or pass the same mapping as `criteria=` to tuner.verify.verify_params. null: reported, not judged.
loops: [roll_rate, pitch_rate, yaw_rate, roll_attitude, pitch_attitude]

limits:                        # on every vehicle checked
  min_gain_margin_dB: 6.0
  min_phase_margin_deg: 45.0
  max_peak_sensitivity_dB: null  # max |S| = 1/(distance of the Nyquist curve to -1); 6 dB is a usual choice
  min_coherence: 0.8           # identification coherence at the crossovers: below it the margins are not trusted
  max_overshoot_pct: 25.0
  max_rise_time_s: null
  max_settling_time_s: null    # to within 5 % of the setpoint
# The same keys, overriding `limits` on the perturbed vehicles only. Relaxed to GM >= 3 dB, PM >= 25 deg
# there (nominal stays 6 dB / 45 deg; no limit cycle anywhere), because the full 45 deg is out of reach on
# this vehicle: at its 8-ms loop one more step of delay costs ~23 deg of phase at an 8-Hz rate crossover,
# and the GWO-300 search of test case 3 (seed 42, quick margin constraint, tight.yaml with the yaw gains)
# found sets with nominal rate PM 48-49 deg whose extra_delay PM is 28-30 deg, GM 3.0-3.4 dB (the best
# of its 300; ZN: 1.8 deg, 0.7 dB), with inertia -30 % / motor tau x0.7 at GM 4.6-5.0 dB, PM 38-44 deg.
perturbed_limits:
  min_gain_margin_dB: 3.0
  min_phase_margin_deg: 25.0

# Still-air hover (configs/missions/hover.yaml): band RMS above band_hz of the body rates and std of
# the motor commands, at most max(floor, reference_factor x the reference set's on the same vehicle).
limit_cycle:
  band_hz: 8.0
  rate_floor_rad_s: 0.05
  motor_floor: 0.02
  reference_factor: 3.0
  # relative to configs/ (or absolute); {vehicle}: the vehicle's name, each preset against its own ZN
  # baseline (none shipped for that vehicle: the floors alone); null: floors only
  reference_params: baselines/zn_{vehicle}.params

# Perturbed vehicles (sitl/vehicle/perturbations.py) checked beside the nominal one;
# sensor_noise_x3 triples the IMU noise and vibration; on a vehicle without them (paper_quad) it is reported
# as not applicable.
robustness: [inertia_+30, inertia_-30, motor_tau_x0.7, motor_tau_x1.5, extra_delay, sensor_noise_x3]

# Loop identification: a Schroeder multisine at each loop break, small enough to stay in the
# small-signal regime (the margins converge as it shrinks: the rotational damping is quadratic).
identification:
  period_s: 4.096
  periods: 4                   # averaged (coherence from their spread)
  warmup_periods: 1            # flown, not analysed (the transient)
  f_min_hz: 0.7
  f_max_hz: 55.0               # below the 62.5-Hz Nyquist frequency of SIM_DT = 8 ms (capped at 0.88 x Nyquist for other steps)
  lines: 100
  # The amplitudes below are reference_vehicle's (tuner/verify/amplitudes.py). On another vehicle the
  # normalised torque is scaled by the torque-authority ratio A_ref / A (A = tau_max / I per axis), so it
  # drives the same angular acceleration and body-rate response (x500: x38, m300: x47), times
  # max(1, torque_per_gyro_noise x SIM_GYRO_NOISE); the attitude loops' rate setpoint is at least
  # noise_rms_factor x SIM_GYRO_NOISE there.
  torque_rms: {roll_rate: 0.0005, pitch_rate: 0.0005, yaw_rate: 0.001}   # normalised torque, at the plant input
  rate_rms_rad_s: {roll_attitude: 0.01, pitch_attitude: 0.01}           # at the rate setpoint
  reference_vehicle: paper_quad
  noise_rms_factor: 3.0
  torque_per_gyro_noise: 400.0  # 1/(rad/s): the scaled torque x max(1, this x SIM_GYRO_NOISE) (coherence >= 0.8 at the crossovers)
  # The judged margins are those in flight: each loop broken with every other loop closed (position
  # hold). loop_alone: also report each loop with the loops outside it held (rate loops in acro,
  # attitude loops without the position and velocity loops), as PX4's autotune designs them, on the
  # nominal vehicle (on the perturbed ones too it took ~35 % of a check for figures nothing judges).
  loop_alone: true

# Step tests injected in the SITL (outer loops held; rate steps in acro), small-signal too.
steps:
  rate_rad_s: 0.1
  attitude_rad: 0.05
  rate_window_s: 0.5
  attitude_window_s: 1.0
