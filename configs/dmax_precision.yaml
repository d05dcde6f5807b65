# The d_max sweep of configs/dmax_sweep.yaml, run until each cell's mean makespan
# is known to ±0.3 %: replications run in blocks of 256 until the 95 % interval of
# the mean makespan of every planner has a half-width of at most 0.3 % of the mean
# (at least 256, at most 100,000 per cell). The makespan's cv grows with d_max (from
# about 4 % to 7 %), so the cells stop at different counts (about 768 to 2560): the
# report's "Replications until the precision target" table says how many each cell
# needed and whether it got there.
name: dmax_precision
scenario: ../data/scenarios/paper_fig7.yaml   # relative to this file
planners:                                     # the first is the reference of comparisons.csv
  - lee2016
  - nearest
  - tsp
  - {name: refine, params: {max_iterations: 100}}   # an iteration limit keeps plans reproducible
sweep:
  uav.range: [7, 10, 15, 20, 25, 30, 35]
noise:
  carrier_speed: {dist: truncnorm, cv: 0.1}
  uav_speed: {dist: truncnorm, cv: 0.1}
  unload_time: {dist: lognormal, cv: 0.2}
replications: {until: {metric: makespan, halfwidth: 0.003, relative: true}, min: 256, max: 100000}
seed: 2016
engine: batch                                 # dessim.batch: whole blocks at once (checked against SimPy)
