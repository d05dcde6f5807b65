# What obstacles cost on a real site. The 27 buildings within 150 m of the centre of the
# Helsinki OpenStreetMap extract (data/scenarios/helsinki_centre.yaml; map data
# © OpenStreetMap contributors, ODbL 1.0) with 12 rooftop tasks, against the very same
# start, rates and tasks with the buildings removed (helsinki_centre_open.yaml): the
# instance axis. Swept: the UAV range d_max. The report's section "What obstacles cost"
# (studies/site_cost.py) pairs each cell on the site with the cell of the open twin and
# gives, per planner, both mean makespans, their ratio and both carrier distances: what
# driving around the buildings, and flying around or over them, costs. (The UAV count is
# not swept: one UAV per task, and more UAVs aboard change nothing in this model.)
name: site_sweep
scenarios:
  - ../data/scenarios/helsinki_centre.yaml
  - ../data/scenarios/helsinki_centre_open.yaml
planners: [lee2016, tsp, nearest, refine]
sweep:
  uav.range: [60, 80, 120]
noise:
  carrier_speed: {dist: truncnorm, cv: 0.1}
  uav_speed: {dist: truncnorm, cv: 0.1}
  unload_time: {dist: lognormal, cv: 0.2}
replications: 100
seed: 2026
engine: batch
