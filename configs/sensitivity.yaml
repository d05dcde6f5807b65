# Which parameter drives the makespan? A Sobol design (scipy.stats.qmc, scrambled)
# of 256 points over the UAV range d_max, the UAV and carrier speeds and the
# noise on the UAV speed, on the paper's Figure 7 scenario. The report plots the
# mean makespan against each parameter (one dot per cell, with a running-mean
# trend) and ranks the parameters by standardised regression coefficients and
# first-order Sobol indices (docs/studies.md, "Designs beyond the grid").
name: sensitivity
scenario: ../data/scenarios/paper_fig7.yaml
planners: [lee2016, nearest, tsp]
design: {kind: sobol, samples: 256, seed: 7}  # 256 = 2**8 keeps the Sobol balance
sweep:
  uav.range: {low: 10, high: 35}              # m (the highest task is below 10 m)
  uav.speed: {low: 0.5, high: 2.0, log: true} # m/s
  carrier.max_speed: {low: 5, high: 20}       # m/s
  noise.uav_speed.cv: {low: 0.0, high: 0.3}   # dimensionless
noise:
  carrier_speed: {dist: truncnorm, cv: 0.1}
  uav_speed: {dist: truncnorm, cv: 0.1}       # its cv is sampled above
  unload_time: {dist: lognormal, cv: 0.2}
replications: 100
seed: 2016
engine: batch
