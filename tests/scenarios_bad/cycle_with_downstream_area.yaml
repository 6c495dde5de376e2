# expect: predecessors form a cycle: a1 -> a3 -> group g1 -> a1
# field: work_areas[1].predecessors
# line: 15
name: bad
site:
  bounds: [0, 0, 20, 10]
crew:
  workers:
    - {id: tier, skill: models/rebar_tie, tool: manual_pliers}
calendar:
  shifts:
    - {start: "07:00", end: "15:00"}
work_areas:
  - {id: a0, x: 4, y: 5, height: 0.1, ties: 10, kind: slab}
  - {id: a1, x: 5, y: 5, height: 0.1, ties: 10, kind: slab, predecessors: [g1]}
  - {id: a2, x: 6, y: 5, height: 0.1, ties: 10, kind: slab, predecessors: [a1]}  # waits for the cycle, not on it
  - {id: a3, x: 7, y: 5, height: 0.1, ties: 10, kind: slab, group: g1, predecessors: [a1]}
