# How often do each planner's UAVs run dry? The paper plans every flight at
# exactly d_max, which leaves no margin: with endurance batteries (range / speed
# seconds of flight) a UAV that flies slower than nominal runs out before its task.
# Swept: the cv of the UAV speed factor (0 = the deterministic case) and the
# planning margin (plan with d_max·(1 − margin), every planner has it).
# Read success_vs_noise.uav_speed.cv.png and risk_tradeoff.png in the report.
name: robustness
scenario: ../data/scenarios/paper_fig7.yaml
set:                                   # fixed changes to the scenario, like --set
  uav.battery: endurance
  uav.range: 15
planners:                              # lee2016 is the reference of comparisons.csv
  - lee2016
  - nearest
  - tsp
  - {name: refine, params: {max_iterations: 100}}   # an iteration limit keeps plans reproducible
sweep:
  noise.uav_speed.cv: [0.0, 0.1, 0.2, 0.3]
  params.margin: [0.0, 0.05, 0.1, 0.2]
noise:
  carrier_speed: {dist: truncnorm, cv: 0.1}
  uav_speed: {dist: truncnorm, cv: 0.1}   # its cv is swept above
  unload_time: {dist: lognormal, cv: 0.2}
replications: 400
seed: 2016
traces: {replications: [0]}
