# rebar_tie.yaml with human timing (issue #15, experiment): the demonstrator's lowering and rising
# re-timed to real people. See models/rebar_tie/NOTES.md, "Human timing".
name: rebar_tie_human
task: tie_area            # both hands inside a work area around the tie point for work_s seconds
height_range: [0.05, 1.6] # work heights sampled per training episode [m]
area_half_size: [0.12, 0.12, 0.10]  # work-area half extents (x toward the worker, y, z) [m]
work_s: 3.0               # hands-in-area time to finish one tie [s]
action_mode: residual     # residual PD targets on the kinematic reference (absolute: plain AMP)
residual_scale: 0.4        # arms [rad per unit action]
residual_scale_trunk: 0.15
residual_scale_legs: 0.1
residual_scale_ankles: 0.05  # stiff ankles: exploration noise there topples the worker
start_phase: lower       # episodes start stepped in, at the work position (the approach walk is the executor's)
reward:                  # Eq. 1-5 of the paper, plus a narrow hands kernel (w_precision; 0 = paper exactly)
  w_task: 0.5
  w_root: 0.5
  w_hands: 0.5
  w_precision: 0.25       # at most 0.125 + 0.25 + 0.125 = ω^T before the tie is done, as after it
  precision_m: 0.12       # r̂_L = 0.1 at the work-area edge: pulls the hands in where the L = 0.5 m term is flat
demonstrations:
  synthetic: {heights: [0.1, 0.5, 0.8, 1.2, 1.5], per_height: 10, seed: 0}
  clips: []               # extra clip files or dataset folders (e.g. imported BVH), relative to this file
reference: {heights: [0.1, 0.5, 0.8, 1.2, 1.5]}  # canonical demonstrator clips blended per height
# Human timing (issue #15): the median lowering and rising times of the seven real CMU bends in
# models/rebar_tie_mocap/demos (cmu_02_06 bends 1-6, cmu_115_06 bend 1; 13-17 and 15-18 frames at 30 fps),
# in place of the demonstrator's 2.0 s / 3.0 s.
demonstrator: {lower_s: 0.5, rise_s: 0.6}
preset: fast8
