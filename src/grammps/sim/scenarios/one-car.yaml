name: one-car
description: >
  One car, five goals, obstacles it does not know about. The first plan assumes an empty world;
  as walls are discovered the path costs change and the goals are visited in another order
  (the paper's figures 2 and 3).
seed: 1
world:
  size: [60, 40]
  obstacles:
    - {type: rect, center: [30, 24], size: [2, 30]}
    - {type: rect, center: [44, 10], size: [16, 2]}
    - {type: circle, center: [15, 12], radius: 3}
  clutter: {count: 12, radius: [0.6, 1.4], clearance: 4}
robots:
  - {name: R1, position: [5, 20], heading: 0, kind: car, speed: 2.0}
goals:
  - {name: G1, position: [18, 32]}
  - {name: G2, position: [42, 33]}
  - {name: G3, position: [54, 20]}
  - {name: G4, position: [44, 5]}
  - {name: G5, position: [22, 5]}
mission: "R1(G1 & G2 & G3 & G4 & G5)"
sim:
  goal_tolerance: 2.0
