# One UGV with two UAVs: `eye` escorts the truck, `relay` flies above it in a higher layer
# and keeps the radio link to `eye` (links), so that it can relay for it over a ridge.
name: relay
world: {builtin: paper}
vehicles:
  - {name: truck, kind: ugv, start: [515, 75], goal: [875, 1092]}
  - {name: eye, kind: uav, escorts: truck, start: [515, 75, 15], goal: [875, 1092, 18]}
  - {name: relay, kind: uav, escorts: truck, start: [515, 75, 30], goal: [875, 1092, 32]}
links: [[eye, relay]]
separation: {uav_m: 10, ugv_m: 10}
seed: 1
