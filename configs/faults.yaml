# A noise file with faults (docs/policies.md, docs/formats.md "Noise files"): UAV speeds
# vary (lognormal, cv 0.15), one launch in ten fails, and a UAV in flight fails at a
# rate of 0.001 per second. Used by the README's closed-loop example:
#   dessim simulate data/scenarios/paper_fig7.yaml --planner tsp --set carrier.uavs=10 \
#     --noise configs/faults.yaml --seed 1 --policy spare
uav_speed: {dist: lognormal, cv: 0.15}
faults:
  launch_failure: 0.1
  uav_failure: {rate: 0.001}
