# The paper's unseen test mission (generalisation check), 9 waypoints in the local
# z-up frame; the first waypoint is the start point on the ground. Cruise speed: MPC_XY_CRUISE.
name: unseen_test
frame: local_enu
acceptance_radius_m: 2.0
time_limit_s: 150
stall_timeout_s: 5
waypoints:
  - [0, 0, 0]
  - [10, 10, 5]
  - [30, 20, 60]
  - [80, 25, 15]
  - [85, 80, 90]
  - [75, 75, 75]
  - [50, 50, 50]
  - [15, 85, 10]
  - [0, 0, 2]
