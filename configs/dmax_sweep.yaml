# The d_max sweep of Lee et al. (2016), Figure 7, under uncertainty: the paper's
# six-task scenario, the UAV range d_max from 7 to 35 m, the paper's planner and two
# baselines against refine (our local search, docs/planners.md), each run 1000 times
# with noisy carrier speed, UAV speed and unload time.
# Run it with `make study` or `dessim study configs/dmax_sweep.yaml`;
# results go to results/dmax_sweep/ (report.md, CSVs, parquet, plots, traces).
name: dmax_sweep
scenario: ../data/scenarios/paper_fig7.yaml   # relative to this file
planners:                                     # the first is the reference of comparisons.csv
  - lee2016
  - nearest
  - tsp
  - {name: refine, params: {max_iterations: 100}}   # an iteration limit keeps plans reproducible
sweep:                                        # cartesian product over dotted scenario paths
  uav.range: [7, 10, 15, 20, 25, 30, 35]
noise:                                        # factors with mean 1 (docs/studies.md)
  carrier_speed: {dist: truncnorm, cv: 0.1}   # factor on max_speed, drawn per leg
  uav_speed: {dist: truncnorm, cv: 0.1}       # factor on UAV speed, drawn per flight
  unload_time: {dist: lognormal, cv: 0.2}     # factor on τ, drawn per unload
replications: 1000
seed: 2016
traces: {replications: [0]}                   # MCAP traces of replication 0 of every cell × planner
