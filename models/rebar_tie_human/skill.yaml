name: rebar_tie_human
task: tie_area
height_range:
- 0.05
- 1.6
area_half_size:
- 0.12
- 0.12
- 0.1
work_s: 3.0
action_mode: residual
residual_scale: 0.4
residual_scale_trunk: 0.15
residual_scale_legs: 0.1
residual_scale_ankles: 0.05
start_phase: lower
reward:
  w_task: 0.5
  w_root: 0.5
  w_hands: 0.5
  w_precision: 0.25
  precision_m: 0.12
demonstrations:
  synthetic:
    heights:
    - 0.1
    - 0.5
    - 0.8
    - 1.2
    - 1.5
    per_height: 10
    seed: 0
  clips: []
reference:
  heights:
  - 0.1
  - 0.5
  - 0.8
  - 1.2
  - 1.5
demonstrator:
  lower_s: 0.5
  rise_s: 0.6
preset: fast8
