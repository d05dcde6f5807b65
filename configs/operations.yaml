# Does reacting pay? The tsp plan of two missions flown open loop, and under three
# policies that react to what happens (docs/policies.md): replan (re-plan the tasks
# not yet launched at every stop and after every fault, from speeds re-estimated from
# the flights so far), guard (drive closer before a flight that could run dry at the
# 5 % quantile of the UAV speed) and spare (send a spare UAV to a failed UAV's task).
# The missions: the Figure 7 tasks and a random 30-task mission, both with endurance
# batteries (a slower UAV covers less ground) and spare UAVs aboard. Swept: the cv of
# the UAV speed factor and the UAV failure rate per second of flight. Every policy of a
# replication meets the same draws (speed factors and faults): the comparisons are
# paired. The report's "Policies" section says where reacting pays, with intervals.
name: operations
scenarios:
  - ../data/scenarios/paper_fig7.yaml
  - {generate: {tasks: 30, seeds: [0]}}
set:
  uav.battery: endurance
  carrier.uavs: 40                       # 34 spares for Figure 7, 10 for the 30 tasks
planners: [tsp]
policies: [open_loop, replan, guard, spare]
sweep:
  noise.uav_speed.cv: [0.0, 0.15, 0.3]
  noise.faults.uav_failure.rate: [0.0, 0.001, 0.01]
noise:
  uav_speed: {dist: lognormal, cv: 0.15}  # its cv is swept above
  faults:
    uav_failure: {rate: 0.001}            # its rate is swept above
replications: 16
seed: 2026
