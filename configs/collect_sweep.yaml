# Collect missions: the carrier takes its UAVs back. Launch and wait (tsp: every stop
# waits for its own UAVs) against refine (leapfrogging: the carrier launches, drives on
# and collects further along) on the Figure 7 collect mission, with endurance batteries (range /
# speed seconds of flight, hovering and queueing included), service times and UAV speed
# noise. Swept: the service time, the cv of the UAV speed factor and the planning margin
# (plan every flight time within endurance·(1 − margin)).
# The report's first paragraph ("What this study shows", studies/findings.py) sums it
# up from summary.csv; read it with success_vs_*.png and risk_tradeoff.png. In short:
# launch and wait plans every round trip at the endurance (its one-way range is what the
# battery allows), so under noise it needs a margin of 0.2 to succeed most of the time;
# refine's leapfrogging plans are about 3x shorter and mostly succeed without a margin.
name: collect-sweep
scenario: ../data/scenarios/paper_fig7_collect.yaml   # 60 s endurance, 2 s landings, return to start
planners:                              # tsp (launch and wait) is the reference of comparisons.csv
  - tsp
  - {name: refine, params: {max_iterations: 300}}   # an iteration limit keeps plans reproducible
sweep:
  uav.service_time: [0, 20]
  noise.uav_speed.cv: [0.0, 0.1, 0.2]
  params.margin: [0.0, 0.1, 0.2]
noise:
  carrier_speed: {dist: truncnorm, cv: 0.1}
  uav_speed: {dist: truncnorm, cv: 0.1}   # its cv is swept above
  unload_time: {dist: lognormal, cv: 0.2}
  service_time: {dist: lognormal, cv: 0.1}
replications: 200
seed: 2026
