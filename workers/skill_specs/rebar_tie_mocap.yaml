# Rebar tying fine-tuned with real motion capture: the CMU bend-downs (../shared/mocap, imported with
#   site-abs import-bvh ../shared/mocap --map cmu --split-bends --work-height 0.15 --skill rebar_tie \
#     --out models/rebar_tie_mocap/demos
# ) replace the synthetic demonstrator's low-height demos; synthetic demos remain above 0.5 m.
# Train with --init-from models/rebar_tie (same env and network), so only the style has to move.
name: rebar_tie_mocap
task: tie_area
height_range: [0.05, 1.6] # work heights sampled per training episode [m]
area_half_size: [0.12, 0.12, 0.10]  # work-area half extents [m]
work_s: 3.0               # hands-in-area time to finish one tie [s]
action_mode: residual
residual_scale: 0.4        # arms [rad per unit action]
residual_scale_trunk: 0.15
residual_scale_legs: 0.1
residual_scale_ankles: 0.05
start_phase: lower
reward: {w_task: 0.5, w_root: 0.5, w_hands: 0.5, w_precision: 0.25, precision_m: 0.12}  # as rebar_tie
demonstrations:
  # 2 clips per height (~530 frames each, ~4.2 k transitions) next to 7 real bends (~740 transitions),
  # so the real clips are ~15 % of the discriminator's demonstration rows rather than ~3 %.
  synthetic: {heights: [0.5, 0.8, 1.2, 1.5], per_height: 2, seed: 0}
  clips: [../../models/rebar_tie_mocap/demos]  # relative to this file
reference: {heights: [0.1, 0.5, 0.8, 1.2, 1.5]}  # the kinematic reference stays the demonstrator's
preset: fast
