# Figure 7 of Lee et al. (2016): six tasks in a 100 m x 100 m x 30 m space.
# Tasks and every rate are the paper's (Sec. 4.2). d_max varies from 7 to 35 m in
# the paper; this file holds the first case, 7 m (use --set uav.range=15 etc.).
# Not stated in the paper, chosen here:
# - start [60, 100], heading atan2(-50, -10) (towards the field centre). The paper
#   gives no start pose. Of 204 candidate poses (points every 10 m along the field's
#   edges and its centre, each with the four axis headings and the heading towards
#   the centre) this is the one from which `lee2016 --param order=closed` tells the
#   paper's whole narrative (6/5/4 clusters at d_max 7/15/25, the tasks of w3 and w4
#   merged at 15, distance and makespan both falling) closest to its d_max = 7
#   figures (202.16 m vs 201.24 m, 53.24 s vs 52.95 s). A pose fit alone reaches
#   0.2 % on the two figures without the narrative. The search is
#   benchmarks/paper_fig7.py; its table is in docs/paper.md.
# - unload per_stop (eq. 1 has one tau per deployment location) and the distance
#   battery (d_max is a "maximum traveling distance").
# - six UAVs, one per task (the paper needs n >= m).
name: paper-fig7
carrier:
  start: [60.0, 100.0]
  heading: -1.7681918866447774
  max_speed: 15.0
  acceleration: 10.0
  turn_rate: 3.0
  unload_time: 4.0
  unload: per_stop
  uavs: 6
uav:
  speed: 1.0
  range: 7.0
  battery: distance
tasks:
  - [57, 11, 4]
  - [76, 59, 5]
  - [17, 37, 6]
  - [13, 75, 7]
  - [9, 26, 5]
  - [50, 70, 3]
