# Ablation of rebar_tie.yaml (issue #15): the same skill, task reward only (w_task 1.0, so the
# discriminator's style reward has weight ω^I = 0). Everything else is rebar_tie.yaml's. Trained into
# models/rebar_tie/methods/task_only and evaluated beside the shipped GAIL model on the same episodes.
name: rebar_tie_task_only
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
  w_task: 1.0            # ω^T = 1, ω^I = 0: no style reward
  w_root: 0.5
  w_hands: 0.5
  w_precision: 0.25       # at most 0.125 + 0.25 + 0.125 = ω^T before the tie is done, as after it
  precision_m: 0.12       # r̂_L = 0.1 at the work-area edge: pulls the hands in where the L = 0.5 m term is flat
demonstrations:
  synthetic: {heights: [0.1, 0.5, 0.8, 1.2, 1.5], per_height: 10, seed: 0}
  clips: []               # extra clip files or dataset folders (e.g. imported BVH), relative to this file
reference: {heights: [0.1, 0.5, 0.8, 1.2, 1.5]}  # canonical demonstrator clips blended per height
preset: fast8
