# What obstacles cost on a real site. The 27 buildings within 150 m of the centre of the
# Helsinki OpenStreetMap extract (data/scenarios/helsinki_centre.yaml; map data
# © OpenStreetMap contributors, ODbL 1.0) with 12 rooftop tasks, against the very same
# start, rates and tasks with the buildings removed (helsinki_centre_open.yaml): the
# instance axis. Swept: the UAV range d_max. Compare each planner's makespan on the two
# instances in summary.csv: the difference is what driving around the buildings, and
# flying around or over them, costs. (The UAV count is not swept: one UAV per task, and
# more UAVs aboard change nothing in this model.) Result (docs/formats.md "What obstacles
# cost"): the buildings cost 1.7-4.3x the open-plane makespan, mostly in driving.
name: site_sweep
scenarios:
  - ../data/scenarios/helsinki_centre.yaml
  - ../data/scenarios/helsinki_centre_open.yaml
planners: [lee2016, tsp, nearest]
sweep:
  uav.range: [60, 80, 120]
noise:
  carrier_speed: {dist: truncnorm, cv: 0.1}
  uav_speed: {dist: truncnorm, cv: 0.1}
  unload_time: {dist: lognormal, cv: 0.2}
replications: 100
seed: 2026
engine: batch
