# Learned walking: follow the next one or two path waypoints (body heading frame), stop at the goal.
# Residual PD targets on a dynamically planned gait cycle (workers/locomotion/planned.py: ZMP preview control,
# whole-body IK, an inverse-dynamics feed-forward on the PD targets; session 9), task reward (velocity toward the
# path's carrot point, heading, lateral deviation, standing still at the goal, upright pelvis, tracking the
# planned reference) plus the discriminator's imitation reward on motion features of real CMU walking.
# Why this reference (models/walk/NOTES.md): with zero residual the CMU-fitted cycle falls after 0.9-1.5 s and
# three training runs (0.8-3 M samples, with and without root assistance) never walked unassisted; the planned
# cycle of 0.3 m / 0.5 s steps, looped open loop, walks 4-5 m in 8-9 s, and in this env on a straight 12 m
# course it stands 3.8-8.1 s (6 episodes). Its speed (0.6 m/s) is below the bar's 0.9-1.5 m/s: the first goal is
# a walk that does not fall; faster planned cycles fall sooner open loop (0.35 m steps: 2.8-3.2 s).
#
# Demonstration clips, imported with
#   site-abs import-bvh FILE.bvh --map cmu --skill walk --out models/walk/demos/{train,held_out}/NAME.npz
# Credit for every clip: The data used in this project was obtained from mocap.cs.cmu.edu. The database
# was created with funding from NSF EIA-0196217. (BVH conversion: B. Hahne / cmuconvert.)
name: walk
task: walk
action_mode: residual      # residual on the planned cycle
residual: {arms: 0.2, trunk: 0.15, legs: 0.25, ankles: 0.2}   # [rad per unit action]; smaller than on the
                           # kinematic cycles (0.3/0.2/0.35/0.3): the reference already walks
course: {length_m: [2.0, 12.0], waypoints: [1, 4], max_turn_deg: 180, start_heading_deg: 180,
         easy_share: 0.5, easy_turn_deg: 30, easy_heading_deg: 20}
                           # easy_share (training only; evaluation draws the full courses): half the training
                           # courses nearly straight, started facing along the path. Run 4 trained on the full
                           # distribution only and never learned to walk at the reference's speed
command: {speed_mps: 0.6, accel_mps2: 1.2, decel_mps2: 0.8, stride_m: 0.6, reference: planned_cycle,
          planned: {step_m: 0.3, step_s: 0.5, pelvis_z: 0.90}}   # stride = two planned steps
reward: {w_task: 0.8, w_velocity: 0.45, w_heading: 0.2, w_lateral: 0.2, w_goal: 0.15, w_upright: 0.15, w_pose: 0.1,
         composition: gated, speed_target: path}   # heading, lateral, upright, pose pay only while moving as commanded (run 3
                               # with "sum" learned to stand still: models/walk/NOTES.md)
         # speed_target path: the velocity target is the path's speed, not the reference gait's (which slows
         # to 0.3 x while the body faces away from the path: run 4 kept facing away and shuffled at 0.18 m/s,
         # matching its target; on a straight course started facing along the path it fell within 2.7 s)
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
preset: walk
