# physics_demo's site tied point by point at table and wall heights: three workers, a prefab table at 0.8 m and
# five wall, column and formwork areas at 1.0-1.5 m (inside the tie-by-tie skill's validated range, 0.60-1.55 m),
# with the tie-by-tie skill
# models/rebar_tie_points. Each tie costs motion: the tool hand reaches the tie point (a closed-loop reach on a
# learned balance residual), the tying gun's 1.0 s cycle runs while it is there, then the next point; an area
# of up to 4 ties is one stance, a larger one is cut into 2 x 2 patches with a side step between them.
# Walking is kinematic playback of a procedural gait (walk:kinematic-gait in the event log).
# Run: site-abs run schedules/physics_tie_by_tie.yaml --out out/physics_tie_by_tie
name: physics_tie_by_tie
description: >
  Tie by tie at table and wall heights: three workers tie a prefab table (0.8 m) and five small wall, column
  and formwork areas (3-6 ties each, tying gun) at 1.0-1.5 m on a 10 m x 8 m site with one obstacle; the upper
  wall strip waits for the one below it.
seed: 7
replications: 5
executor: physics
dispatch: nearest
site:
  bounds: [0, 0, 10, 8]
  entrance: [0.5, 0.5]
  clearance: 0.3
  obstacles:
    - {id: column_stack, box: [4.5, 3.0, 5.5, 4.0]}
crew:
  workers:
    - {id: tier, count: 3, skill: models/rebar_tie_points, tool: tying_gun}
calendar:
  shifts:
    - {start: "07:00", end: "15:30", breaks: [{start: "12:00", end: "12:30"}]}
work_areas:   # all inside the skill's validated range (0.60-1.55 m, models/rebar_tie_points/metrics.json)
  - {id: wall_a, x: 2.5, y: 2.0, height: 1.0, ties: 6, kind: wall}
  - {id: wall_b, x: 7.0, y: 2.0, height: 1.2, ties: 3, kind: wall}
  - {id: wall_a_top, x: 2.5, y: 2.0, height: 1.45, ties: 4, kind: wall, predecessors: [wall_a]}
  - {id: column_a, x: 3.0, y: 6.0, height: 1.3, ties: 3, kind: column}
  - {id: table_a, x: 7.5, y: 6.0, height: 0.8, ties: 4, kind: table}
  - {id: formwork, x: 8.5, y: 4.0, height: 1.5, ties: 4, kind: wall}
interference:
  calibration: models/interference/physics_crowd.json   # fitted to physics runs of physics_crowd.yaml (site-abs calibrate-interference)
