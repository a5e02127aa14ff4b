name: two-cars
description: >
  Two cars share one map and a pool of goals, "(R1 | R2)(G1 & ... & G7)". The first split assumes
  an empty world; a long wall neither car knows about makes some goals dear for one car and
  cheap for the other, and the mission planner trades them (the paper's figures 4 and 5).
seed: 2
world:
  size: [80, 50]
  obstacles:
    - {type: rect, center: [40, 25], size: [56, 2]}
    - {type: rect, center: [22, 36], size: [2, 8]}
    - {type: circle, center: [55, 10], radius: 3}
  clutter: {count: 14, radius: [0.6, 1.3], clearance: 5}
robots:
  - {name: R1, position: [5, 10], heading: 0, kind: car, speed: 2.5}
  - {name: R2, position: [5, 42], heading: 0, kind: car, speed: 2.5}
goals:
  - {name: G1, position: [24, 12]}
  - {name: G2, position: [42, 6]}
  - {name: G3, position: [62, 29]}
  - {name: G4, position: [74, 12]}
  - {name: G5, position: [30, 43]}
  - {name: G6, position: [50, 36]}
  - {name: G7, position: [40, 29]}
mission: "(R1 | R2)(G1 & G2 & G3 & G4 & G5 & G6 & G7)"
