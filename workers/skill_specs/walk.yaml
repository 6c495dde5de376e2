# Learned walking: follow the next one or two path waypoints (body heading frame), stop at the goal.
# Residual PD targets on planned steps chosen one at a time (workers/locomotion/stepping.py, session 12): a
# family of steady planned cycles (ZMP preview control, whole-body IK, inverse-dynamics feed-forward;
# workers/locomotion/planned.py) over step length 0 / 0.15 / 0.3 m and heading change -0.3..0.3 rad per
# 0.5 s step, entered through the plan's own start from standing and left through its own stop; each step's
# length and turn are chosen from the body's pose and the path (turn in place when facing away). Task reward
# (velocity toward the path's carrot point at the planned speed, heading, turning at the planned yaw rate,
# lateral deviation, standing still at the goal, upright pelvis, tracking the reference) plus the
# discriminator's imitation reward on motion features of real CMU walking.
# Why this reference (models/walk/NOTES.md): with zero residual, on 40 evaluation courses from standing, the
# single planned cycle of sessions 9-11 (blended in by the reference speed, no turning) stands a median 1.5 s;
# the planned steps stand 5.7 s, turn in place as planned (255 of 258 degrees open loop) and stop. Run 5 with
# the single cycle: 124 of 200 evaluation courses fell within 3 s of a standing start turned off the path.
# Its speed (0.6 m/s) is below the bar's 0.9-1.5 m/s: the first goal is a walk that does not fall.
#
# Demonstration clips, imported with
#   site-abs import-bvh FILE.bvh --map cmu --skill walk --out models/walk/demos/{train,held_out}/NAME.npz
# Credit for every clip: The data used in this project was obtained from mocap.cs.cmu.edu. The database
# was created with funding from NSF EIA-0196217. (BVH conversion: B. Hahne / cmuconvert.)
name: walk
task: walk
action_mode: residual      # residual on the planned steps
residual: {arms: 0.2, trunk: 0.15, legs: 0.25, ankles: 0.2}   # [rad per unit action]; smaller than on the
                           # kinematic cycles (0.3/0.2/0.35/0.3): the reference already walks
course: {length_m: [2.0, 12.0], waypoints: [1, 4], max_turn_deg: 180, start_heading_deg: 180,
         easy_share: 0.25, easy_turn_deg: 30, easy_heading_deg: 20}
                           # easy_share (training only; evaluation draws the full courses): a quarter of the
                           # training courses nearly straight, started facing along the path (0.5 in run 5; the
                           # turns are now the reference's, and the full courses are where it turns in place)
command: {speed_mps: 0.6, accel_mps2: 1.2, decel_mps2: 0.8, stride_m: 0.6, reference: planned_family,
          planned: {step_m: 0.3, step_s: 0.5, pelvis_z: 0.90},   # the longest planned step; stride = two steps
          stepper: {turn_walk_deg: 8.6, turn_place_deg: 17.2, turn_in_place_deg: 34.4, lookahead_m: 0.45,
                    stop_m: 0.2, start_steps: 2}}
                           # turns per step: 0.15 rad walking, 0.3 rad in place (open loop, zero residual, the planned
                           # in-place turn of 0.3 rad per step stood 10.3 of 10.3 s); in place above 0.6 rad of error
time_limit: {speed_mps: 0.5, slack_s: 12.0}   # path length / 0.5 m/s + 12 s: a 180-degree start turn takes 5.5 s,
                           # the planned start 1.8 s and the stop 2.5 s (8 s before)
observe_reference: true   # session 13: the 28 reference joints the next residual is added to, in the observation:
                          # the phase and the reference speed alone do not tell a turn in place, the planned start or
                          # the stop from a straight step (run 9 marched in place and never turned; models/walk/NOTES.md)
reward: {w_task: 0.8, w_velocity: 0.25, w_heading: 0.05, w_lateral: 0.1, w_goal: 0.1, w_upright: 0.1, w_pose: 0.3,
         w_turn: 0.1, turn_sigma: 0.3, composition: sum, speed_target: reference}
         # session 13 (run 11): DeepMimic-weighted. Pose tracking of the planned step 0.3, velocity toward the carrot
         # point at the planned speed 0.25, yaw rate of the planned step 0.1 (averaged over a step, sigma 0.3 rad/s),
         # lateral 0.1, standing at the goal 0.1, upright 0.1, heading 0.05; the terms add. A body that marches
         # without turning loses the pose and turn shares on every step of a planned turn. Before (runs 6-9):
         # gated_turn (heading, lateral, upright and pose paid only while velocity and yaw rate matched, with a 0.3
         # floor): run 6 marched in place facing away, run 7 (no floor) never lived past the planned start, run 9
         # stayed up but marched in place (models/walk/NOTES.md).
# Mid-walk starts: half the training episodes (the walk preset's rsi_prob 0.5) start in a steady state of one of
# the family's cycles (450 states), the step chooser on that cycle; the others from standing, as every evaluation.
# Run 8 had none (only standing starts): with the exploration noise (log-std -1.2) the planned start from standing
# falls in 1.0 s where the deterministic zero residual stands 5.8 s (even log-std -2.0: 1.9 s).
# No root assistance: the runs that had it (NOTES) walked only while it held them.
demonstrations:
  clips: [../../models/walk/demos/train]        # relative to this file
  held_out: [../../models/walk/demos/held_out]  # never used for training: style is measured on them
  sources:
    - {clip: train/cmu_07_02.npz, repository: una-dinosauria/cmu-mocap, path: 07/07_02.bvh,
       commit: 34e1472e5b8c234d40a62bb9cd969b5910fa1803, trial: "subject 7 trial 2: walk"}
    - {clip: train/cmu_16_30.npz, repository: una-dinosauria/cmu-mocap, path: 016/16_30.bvh,
       commit: 62ac0fb0ec43cff2bf66426928f4fa6682d4bbdc, trial: "subject 16 trial 30: walk, 90-degree right turn"}
    - {clip: held_out/cmu_35_01.npz, repository: una-dinosauria/cmu-mocap, path: 035/35_01.bvh,
       commit: 62ac0fb0ec43cff2bf66426928f4fa6682d4bbdc, trial: "subject 35 trial 1: walk",
       derived: "sources/cmu_35_01_30fps_1s.bvh = reference-pose line + capture frames 1, 5, ..., 121 (every 4th, 1.0 s) of the 120 fps file, values copied unchanged, Frame Time .0333333"}
    - {clip: held_out/cmu_06_01.npz, repository: una-dinosauria/cmu-mocap, path: 06/06_01.bvh,
       commit: 34e1472e5b8c234d40a62bb9cd969b5910fa1803, trial: "subject 6 trial 1: walk",
       derived: "sources/cmu_06_01_30fps_0.64s.bvh = reference-pose line + capture frames 1, 5, ..., 77 (every 4th, 0.64 s), values copied unchanged, Frame Time .0333333"}
preset: walk_quiet   # log-std -2.0: the walk preset's -1.2 toppled the planned start within ~1 s (run 8)
