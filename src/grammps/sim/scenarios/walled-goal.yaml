name: walled-goal
description: >
  Two cars, four goals, and one goal (G3) walled in where nobody knows. When the walls are
  found the goal is reported unreachable, and the rest of the mission is completed.
seed: 4
world:
  size: [70, 40]
  obstacles:
    # a closed box around G3
    - {type: rect, center: [50, 32], size: [12, 1.5]}
    - {type: rect, center: [50, 20], size: [12, 1.5]}
    - {type: rect, center: [44, 26], size: [1.5, 13.5]}
    - {type: rect, center: [56, 26], size: [1.5, 13.5]}
    - {type: circle, center: [25, 20], radius: 3}
  clutter: {count: 8, radius: [0.6, 1.2], clearance: 5}
robots:
  - {name: R1, position: [5, 8], heading: 0, kind: car, speed: 2.0}
  - {name: R2, position: [5, 32], heading: 0, kind: car, speed: 2.0}
goals:
  - {name: G1, position: [22, 8]}
  - {name: G2, position: [28, 33]}
  - {name: G3, position: [50, 26]}
  - {name: G4, position: [64, 8]}
mission: "(R1 | R2)(G1 & G2 & G3 & G4)"
sim:
  goal_tolerance: 2.0
