name: walled-amendment
description: >
  Two cars, four goals. Walls go up around G3 at t = 2 s, where nobody sees them; the cars
  find them while trying to get in, and G3 is reported unreachable. At t = 130 s the operator
  amends the mission: G3 is dropped, and a new goal, G5, is sent instead (the scheduled
  amendment below). The cars complete the amended mission.
seed: 4
world:
  size: [70, 40]
  obstacles:
    - {type: circle, center: [25, 20], radius: 3}
  clutter: {count: 8, radius: [0.6, 1.2], clearance: 5}
events:
  # a closed box around G3 (nobody is near when it goes up)
  - {type: obstacle, at: 2, shape: {type: rect, center: [50, 32], size: [12, 1.5]}}
  - {type: obstacle, at: 2, shape: {type: rect, center: [50, 20], size: [12, 1.5]}}
  - {type: obstacle, at: 2, shape: {type: rect, center: [44, 26], size: [1.5, 13.5]}}
  - {type: obstacle, at: 2, shape: {type: rect, center: [56, 26], size: [1.5, 13.5]}}
robots:
  - {name: R1, position: [5, 8], heading: 0, kind: car, speed: 2.0}
  - {name: R2, position: [5, 32], heading: 0, kind: car, speed: 2.0}
goals:
  - {name: G1, position: [22, 8]}
  - {name: G2, position: [28, 33]}
  - {name: G3, position: [50, 26]}
  - {name: G4, position: [64, 8]}
mission: "(R1 | R2)(G1 & G2 & G3 & G4)"
amendments:
  # G3 is walled off: the operator drops it and sends a car to G5, outside the box
  - time: 130
    mission: "(R1 | R2)(G5)"
    goals: [{name: G5, position: [63, 22]}]
sim:
  goal_tolerance: 2.0
