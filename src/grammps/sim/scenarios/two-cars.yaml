name: two-cars
description: >
  Two cars share one map and a pool of goals, "(R1 | R2)(G1 & ... & G8)". The first split
  assumes an empty world and sends R1 north to G7, ten metres away; R1 finds the long wall in
  between, the costs change, and the mission planner trades goals between the cars, each of
  them driving on the map both have made (the paper's figures 4 and 5).
seed: 2
world:
  size: [80, 50]
  obstacles:
    - {type: rect, center: [40, 25], size: [58, 2]}
    - {type: rect, center: [38, 38], size: [2, 8]}
    - {type: circle, center: [45, 12], radius: 3}
  clutter: {count: 14, radius: [0.6, 1.3], clearance: 5}
robots:
  - {name: R1, position: [20, 17], heading: 90, kind: car, speed: 2.5}
  - {name: R2, position: [62, 44], heading: 180, kind: car, speed: 2.5}
goals:
  - {name: G1, position: [33, 9]}
  - {name: G2, position: [57, 7]}
  - {name: G3, position: [72, 14]}
  - {name: G4, position: [48, 38]}
  - {name: G5, position: [30, 43]}
  - {name: G6, position: [12, 38]}
  - {name: G7, position: [20, 31]}
  - {name: G8, position: [70, 40]}
mission: "(R1 | R2)(G1 & G2 & G3 & G4 & G5 & G6 & G7 & G8)"
sim:
  goal_tolerance: 2.0
