# A collect mission on the tasks of Figure 7 of Lee et al. (2016): the carrier takes
# its UAVs back. The tasks and the carrier's rates are those of paper_fig7.yaml; the
# start pose (100, 100) facing +y is the one paper_fig7.yaml had before its pose was
# fitted to the paper's narrative (docs/paper.md), kept so that the worked example of
# docs/formats.md stays as computed. The paper covers only deployment, so the rest is
# chosen here:
# - every UAV serves its task for 10 s, airborne, then flies straight back to the
#   ground point of its recovery stop (a plan's stops list it in `recover`);
# - landing and stowing a UAV takes 2 s, one UAV at a time;
# - the endurance battery is required for a collect mission: 60 m at 1 m/s is 60 s
#   of flight (out, service, back, hovering and landing), launch to stowed;
# - the carrier drives back to its start after the last stop.
name: paper-fig7-collect
mission: collect
carrier:
  start: [100.0, 100.0]
  heading: 1.5707963267948966
  max_speed: 15.0
  acceleration: 10.0
  turn_rate: 3.0
  unload_time: 4.0
  unload: per_stop
  uavs: 6
  recover_time: 2.0
  return_to_start: true
uav:
  speed: 1.0
  range: 60.0
  battery: endurance
  service_time: 10.0
tasks:
  - [57, 11, 4]
  - [76, 59, 5]
  - [17, 37, 6]
  - [13, 75, 7]
  - [9, 26, 5]
  - [50, 70, 3]
