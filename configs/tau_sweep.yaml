# The unload time τ: one τ per stop (the paper's eq. 1) against one τ per UAV,
# for τ from 0 to 16 s, at d_max = 15 m. Planners that group tasks at fewer stops
# gain with per_stop unloading and lose part of that gain with per_uav.
name: tau_sweep
scenario: ../data/scenarios/paper_fig7.yaml
set:
  uav.range: 15
planners: [lee2016, nearest, tsp]
sweep:
  carrier.unload: [per_stop, per_uav]
  carrier.unload_time: [0, 1, 2, 4, 8, 16]
noise:
  carrier_speed: {dist: truncnorm, cv: 0.1}
  uav_speed: {dist: truncnorm, cv: 0.1}
  unload_time: {dist: lognormal, cv: 0.2}
replications: 500
seed: 2016
