# Noise for one simulated mission: `dessim simulate SCENARIO --noise configs/noise.yaml
# --seed 3`. Each entry is a factor with mean 1 on a nominal value, drawn per use from
# the seeded generator: the carrier's top speed per leg, each UAV's speed per flight,
# the unload time τ per unload. dist: fixed | truncnorm | lognormal | uniform | gamma;
# cv: its coefficient of variation (dimensionless). The same noise as the studies in
# this folder; the format is in docs/formats.md ("Noise").
carrier_speed: {dist: truncnorm, cv: 0.1}
uav_speed: {dist: truncnorm, cv: 0.1}
unload_time: {dist: lognormal, cv: 0.2}
