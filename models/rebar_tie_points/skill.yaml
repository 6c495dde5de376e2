name: rebar_tie_points
task: tie_area
height_range:
- 0.05
- 1.55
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
start_noise: body
end_slack_s: 3.0
reward:
  w_task: 0.8
  w_root: 0.1
  w_hands: 0.1
  w_precision: 0.3
  precision_m: 0.1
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
  rise_s: 0.8
ties:
  count:
  - 1
  - 4
  spacing_m:
  - 0.1
  - 0.2
  cycle_s:
  - 0.8
  - 6.0
  reach_tol_m: 0.03
  tool_hand: right
  vertical_from_m: 1.0
  w_tie: 10.0
  reach_allow_s: 2.0
  reach_reference: true
  reach_tau_s: 0.2
  reach_gravity: true
  reach_feedback_per_s: 8.0
  reach_feedback_damping_m: 0.05
  reach_feedback_trunk: twist_bend
  reach_retract_tau_s: 0.05
height_sampling:
  mode: adaptive
  bin_m: 0.05
  uniform_share: 0.5
  ema: 0.05
selection:
  every: 65536
  start: 0.5
  bins: 16
  episodes: 8
  seed: 30000000
preset: fast8
