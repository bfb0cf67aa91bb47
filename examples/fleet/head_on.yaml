# Two UAV-UGV pairs meeting head-on on the trunk road: one drives north, the other south.
name: head-on
world: {builtin: paper}
vehicles:
  - {name: north, kind: ugv, start: [515, 75], goal: [875, 1092]}
  - {name: north_eye, kind: uav, escorts: north, start: [515, 75, 15], goal: [875, 1092, 18]}
  - {name: south, kind: ugv, start: [880, 1099], goal: [505, 65]}
  - {name: south_eye, kind: uav, escorts: south, start: [880, 1099, 30], goal: [505, 65, 30]}
separation: {uav_m: 10, ugv_m: 10}
seed: 1
