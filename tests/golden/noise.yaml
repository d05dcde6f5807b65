carrier_speed: {dist: truncnorm, cv: 0.1}
uav_speed: {dist: truncnorm, cv: 0.15}
unload_time: {dist: lognormal, cv: 0.2}
