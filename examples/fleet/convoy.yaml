# A convoy of three UAV-UGV pairs on one road: the south road east, then the trunk north.
name: convoy
world: {builtin: paper}
vehicles:
  - {name: lead, kind: ugv, start: [520, 68], goal: [875, 1092]}
  - {name: lead_eye, kind: uav, escorts: lead, start: [520, 68, 18], goal: [875, 1092, 18]}
  - {name: middle, kind: ugv, start: [490, 68], goal: [846, 1085]}
  - {name: middle_eye, kind: uav, escorts: middle, start: [490, 68, 18], goal: [846, 1085, 18]}
  - {name: last, kind: ugv, start: [460, 68], goal: [817, 1077]}
  - {name: last_eye, kind: uav, escorts: last, start: [460, 68, 18], goal: [817, 1077, 18]}
separation: {uav_m: 10, ugv_m: 10}
seed: 1
