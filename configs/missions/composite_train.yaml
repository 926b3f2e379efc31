# The paper's composite training mission (short hops, long transits, climbs and
# descents), 9 waypoints in the local z-up frame, starting on the ground at (0, 0, 0).
# Waypoints from the paper's public implementation; 2 m acceptance, 150 s limit. No speed is set, so
# the vehicle cruises at MPC_XY_CRUISE (PX4's 5 m/s default, the paper's speed) and a tuner may vary it.
name: composite_train
frame: local_enu
acceptance_radius_m: 2.0
time_limit_s: 150
stall_timeout_s: 5
waypoints:
  - [10, 10, 70]
  - [90, 10, 70]
  - [90, 90, 90]
  - [10, 90, 20]
  - [50, 50, 40]
  - [60, 60, 40]
  - [70, 70, 80]
  - [80, 80, 40]
  - [10, 10, 1]
