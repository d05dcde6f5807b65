# helsinki_centre.yaml with its obstacles (and clearances) removed: the same start, rates and
# tasks in an empty plane, the reference of configs/site_sweep.yaml.
# Command: `dessim import osm ../shared/maps/Helsinki.osm.pbf -o data/scenarios/helsinki_centre.yaml --within 150.0 --tasks 12 --seed 0 --range 80.0`
# Map data © OpenStreetMap contributors, under the ODbL 1.0 (openstreetmap.org/copyright)
# 27 buildings (2 building:part volumes) as 27 obstacles; heights: 2 from height, 5 from building:levels × 3 m, 20 default 10 m, 0 by --height
# Frame: local east-north metres, +proj=aeqd +lat_0=60.1715863 +lon_0=24.94429035 +x_0=0 +y_0=0 +datum=WGS84 +units=m +no_defs (origin lat, lon 60.1715863, 24.9442903)
# Tasks: 12 rooftop inspections 5 m above buildings (seed 0)
name: helsinki_centre_open
carrier:
  start: [0.0, 0.0]
  heading: 0.0
  max_speed: 2.0
  acceleration: 1.0
  turn_rate: 1.0
  unload_time: 4.0
  unload: per_stop
  uavs: 12
uav: {speed: 10.0, range: 80.0, battery: distance}
tasks:
- [-123.68, -71.053, 19.0]
- [114.144, 29.877, 15.0]
- [129.889, -30.185, 15.0]
- [-107.254, -45.395, 15.0]
- [-205.637, 3.738, 17.0]
- [136.484, -81.525, 26.0]
- [136.484, -81.525, 26.0]
- [74.037, 89.422, 15.0]
- [18.907, 11.275, 15.0]
- [114.144, 29.877, 15.0]
- [-104.918, -88.468, 15.0]
- [129.889, -30.185, 15.0]
