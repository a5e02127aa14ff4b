name: takeover
description: >
  Two cars on a course like the paper's live run: R1 breaks down on reaching its first goal, and
  the goal it still had to visit is taken over by R2 (the paper's figure 9).
seed: 3
world:
  size: [70, 40]
  obstacles:
    - {type: rect, center: [35, 20], size: [2, 18]}
    - {type: rect, center: [18, 28], size: [10, 2]}
    - {type: rect, center: [52, 12], size: [10, 2]}
  clutter: {count: 8, radius: [0.6, 1.2], clearance: 5}
robots:
  - {name: R1, position: [5, 8], heading: 0, kind: car, speed: 2.0}
  - {name: R2, position: [65, 32], heading: 180, kind: car, speed: 2.0}
goals:
  - {name: G1, position: [20, 10]}
  - {name: G2, position: [14, 35]}
  - {name: G3, position: [55, 25]}
  - {name: G4, position: [60, 5]}
mission: "(R1 | R2)(G1 & G2 & G3 & G4)"
events:
  - {type: fail, robot: R1, on_goal: G1}
sim:
  goal_tolerance: 2.0
