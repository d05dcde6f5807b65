# Figure 7 of Lee et al. (2016): six tasks in a 100 m x 100 m x 30 m space.
# Tasks and every rate are the paper's (Sec. 4.2). d_max varies from 7 to 35 m in
# the paper; this file holds the first case, 7 m (use --set uav.range=15 etc.).
# Not stated in the paper, chosen here:
# - start [0, 0], heading 0: the figure's space spans [0, 100] x [0, 100] and its
#   origin corner is the natural place for the carrier to enter; heading +x.
# - unload per_stop (eq. 1 has one tau per deployment location) and the distance
#   battery (d_max is a "maximum traveling distance").
# - six UAVs, one per task (the paper needs n >= m).
name: paper-fig7
carrier:
  start: [0.0, 0.0]
  heading: 0.0
  max_speed: 15.0
  acceleration: 10.0
  turn_rate: 3.0
  unload_time: 4.0
  unload: per_stop
  uavs: 6
uav:
  speed: 1.0
  range: 7.0
  battery: distance
tasks:
  - [57, 11, 4]
  - [76, 59, 5]
  - [17, 37, 6]
  - [13, 75, 7]
  - [9, 26, 5]
  - [50, 70, 3]
