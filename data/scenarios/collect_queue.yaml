# A collect mission in which UAVs hover and queue to land: the worked example of the
# landing queue (docs/traces.md; paper_fig7_collect.yaml is the one of docs/formats.md,
# where each UAV finds the pad free). Two clusters of four tasks, 20–40 m around a
# stop each: planned by `tsp` (one stop per cluster, `unload: per_stop`), the four UAVs
# of a stop launch together and come back within a few seconds of each other, and a
# landing takes 4 s, one UAV at a time, so that the later ones hover over the stop
# (`waiting`) until the pad is free. The rest is chosen to keep the mission short:
# - UAVs fly at 2 m/s and serve their task for 10 s, airborne;
# - the endurance battery is required for a collect mission: 120 m at 2 m/s is 60 s
#   of flight (out, service, back, hovering and landing), launch to stowed;
# - the carrier drives back to its start after the last stop.
name: collect-queue
mission: collect
carrier:
  start: [0.0, 0.0]
  heading: 0.0
  max_speed: 10.0
  acceleration: 5.0
  turn_rate: 3.0
  unload_time: 4.0
  unload: per_stop
  uavs: 8
  recover_time: 4.0
  return_to_start: true
uav:
  speed: 2.0
  range: 120.0
  battery: endurance
  service_time: 10.0
tasks:
  - [60, 25, 5]
  - [75, -20, 5]
  - [45, -28, 5]
  - [88, 12, 5]
  - [150, 30, 6]
  - [170, -25, 6]
  - [135, -30, 6]
  - [185, 15, 6]
