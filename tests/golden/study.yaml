# Golden study for the refactoring test: small, deterministic (refine runs a
# fixed number of iterations), every planner family, both engines' inputs.
name: golden
scenario: ../../data/scenarios/paper_fig7.yaml
planners:
  - lee2016
  - nearest
  - tsp
  - {name: refine, params: {max_iterations: 150}}
sweep:
  uav.range: [10, 25]
noise:
  carrier_speed: {dist: truncnorm, cv: 0.1}
  uav_speed: {dist: truncnorm, cv: 0.1}
  unload_time: {dist: lognormal, cv: 0.2}
replications: 60
seed: 7
