# Planners compared over a family of instances: 20 random missions of 30 tasks
# (dessim.generate, seeds 0-19) and, where the shared folder of public benchmark
# instances is present (../../shared/instances/, relative to this file), the TSP
# with Drone instance with a flight limit and Behdani & Smith's ten-target CETSP
# instance. Each instance is a value of the axis `instance`. The report
# aggregates over instances: mean and geometric-mean ratio of each planner's mean
# makespan to lee2016's, win rate with its interval, and a Dolan-More
# performance profile. The exact planner refuses missions of more than 7 tasks,
# so it is not listed: every instance here has 9 or more.
name: instances
scenarios:
  - {generate: {tasks: 30, seeds: 20}}
  - {import: {format: tspd, path: ../../shared/instances/tspd/uniform-51-n10-maxradius-40.txt, optional: true}}
  - {import: {format: behdani, path: ../../shared/instances/cetsp_behdani/tp-10-0, range: 2.0, optional: true}}
planners:
  - lee2016
  - nearest
  - tsp
  - {name: refine, params: {max_iterations: 100}}   # an iteration limit keeps plans reproducible
noise:
  carrier_speed: {dist: truncnorm, cv: 0.1}
  uav_speed: {dist: truncnorm, cv: 0.1}
  unload_time: {dist: lognormal, cv: 0.2}
replications: 256
seed: 2016
engine: batch
