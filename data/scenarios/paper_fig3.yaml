# Figure 3 of Lee et al. (2016): two tasks in a 50 m x 50 m x 30 m space with
# v_C^max = 10 m/s, omega_C = 2 rad/s, a_C = 5 m/s^2, tau = 1 s, v_R = 2 m/s.
# Not stated in the paper, chosen here:
# - the task positions: two tasks at different heights inside the 50 x 50 x 30 m
#   box, far enough apart that one stop cannot serve both at once cheaply;
# - the range d_max = 30 m (the height of the space, so every point of it can be
#   reached from the ground directly below);
# - start [0, 0], heading 0, per_stop unloading, distance battery, two UAVs.
name: paper-fig3
carrier:
  start: [0.0, 0.0]
  heading: 0.0
  max_speed: 10.0
  acceleration: 5.0
  turn_rate: 2.0
  unload_time: 1.0
  unload: per_stop
  uavs: 2
uav:
  speed: 2.0
  range: 30.0
  battery: distance
tasks:
  - [20.0, 15.0, 10.0]
  - [40.0, 40.0, 20.0]
