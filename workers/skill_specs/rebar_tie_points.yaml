# Tie by tie (issue #15, item 2): rebar_tie_human's body, timing and demonstrations, with the work area's
# individual tie points reached one after another by the tool hand (workers/tie_points.py). A tie advances
# only while the tool (right) hand is within 3 cm of the point and the holding (left) hand is inside the
# work-area box around it; it is done after the tool's cycle time. See docs/tie_by_tie.md.
name: rebar_tie_points
task: tie_area
height_range: [0.05, 1.55] # work heights sampled per training episode [m]; every tying model here fails at 1.60
area_half_size: [0.12, 0.12, 0.10]  # the holding hand's box around the current tie point (x toward the worker, y, z) [m]
work_s: 3.0               # length of the reference's tie phase [s]; its clock holds there while ties remain
action_mode: residual
residual_scale: 0.4        # arms [rad per unit action]
residual_scale_trunk: 0.15
residual_scale_legs: 0.1
residual_scale_ankles: 0.05
start_phase: lower        # episodes start stepped in, at the work position
start_noise: body         # the start noise moves the body only and leaves the tie points, as the executor's placement
                          # does ('rigid' moved body and points together: the policy never met an offset from its points).
                          # Session 12, seeds 0/1/2 with 'body' and selection: 143 / 143 / 135 of 144 site rollouts
                          # with the placement noise (models/rebar_tie_points/NOTES.md)
end_slack_s: 3.0          # stand this long after the rise (default 1.5 s): with 1.5 s, policies stood up and toppled
                          # backwards 1-2 s later, mostly after the episode's end (measured at 0.45 m, docs/tie_by_tie.md)
reward:
  w_task: 0.8             # ω^I = 0.2: the demonstrations hold both hands at the area centre, so a strong style
                          # reward pulls the reach back (measured with 0.5: the tool hand settled 4-5 cm off
                          # points the reference alone reached within 1 cm; docs/tie_by_tie.md)
  w_root: 0.1             # small shaping: with 0.25/0.25/0.5 a policy hovering 3-4 cm from the point earned
  w_hands: 0.1            # 0.52 per step to the time limit, as much as tying and rising (measured, docs/tie_by_tie.md);
  w_precision: 0.3        # now at most 0.36 per step before the last tie, against w_tie and ω^T after it
  precision_m: 0.10       # r̂_L = 0.1 at 10 cm: 0.32 at 7 cm, 0.81 at the 3 cm tie tolerance, 0.98 at 1 cm
                          # (0.06 m left the last 4-7 cm almost without gradient: 0.04 at 7 cm; measured, docs/tie_by_tie.md)
demonstrations:
  synthetic: {heights: [0.1, 0.5, 0.8, 1.2, 1.5], per_height: 10, seed: 0}
  clips: []
reference: {heights: [0.1, 0.5, 0.8, 1.2, 1.5]}
demonstrator: {lower_s: 0.5, rise_s: 0.8}   # lowering at human timing (median of 7 real CMU bends: 0.5 s); the rise
    # 0.8 s against the bends' 0.6 s since session 10: with 0.6 s the body stood up from the mid-height squat
    # (0.25-0.55 m) with its centre of mass moving back and toppled within a second (session 9's model: 0.00-0.50
    # success there); its weights with a 0.8 s reference rise stood 54 of 54 episodes at 0.05-1.55 m, 0.75 s 16 of
    # 18 at 0.3-0.5 m (benchmarks/tie_rise_probe.py; models/rebar_tie_points/NOTES.md)
# Tool cycles: tying guns under 1 s (MAX RB441T) to 1.6 s (BNT-64) per CPWR Construction Solutions
# 'Rebar-Tying Tool'; pliers about 6 s (assumption, schedules/README.md: 7.5 s per tie including the move). Training draws 0.8-6 s.
# Spacing: mats and walls are commonly laid at 0.10-0.30 m bar spacing (assumption); a patch from one
# stance holds 1-4 points (a row of up to 3, or 2 x 2), the points within reach of the standing worker.
# The kinematic reference reaches each point: arms and trunk solved by IK (workers/tie_points.py reach_offsets:
# tool hand on the point, holding hand 8 cm beside it), moved to the next point with a 0.2 s time constant;
# the learned residual corrects it in the physics. reach_gravity: the offsets also hold the arms, neck and
# trunk against gravity under PD (tau_g / k_p); without it the arms sag by about the tie tolerance.
ties: {count: [1, 4], spacing_m: [0.10, 0.20], cycle_s: [0.8, 6.0], reach_tol_m: 0.03, tool_hand: right,
       vertical_from_m: 1.0, w_tie: 10.0, reach_allow_s: 2.0, reach_reference: true, reach_tau_s: 0.2, reach_gravity: true,
       reach_feedback_per_s: 8.0, reach_feedback_damping_m: 0.05, reach_feedback_trunk: twist_bend,
       reach_retract_tau_s: 0.05}
# reach_feedback_per_s: the arms' closed-loop reach (workers/tie_points.py ReachFeedback): the open-loop IK misses
# by 1-5 cm once the body leans in the physics; with the loop closed the tool hand comes within 0.1-1.5 cm at
# 0.1-1.55 m (rebar_tie_human's weights, no training; docs/tie_by_tie.md). Gain 8/s: a 0.125 s time constant.
# reach_retract_tau_s: the arms come back with a 0.05 s time constant once the last tie is done (reach_tau_s 0.2 s
# before): on session 8's intermediate checkpoint that cut the falls after the rise at 0.25 / 0.45 m from 1 / 4 to
# 0 / 2 of 6 episodes (docs/tie_by_tie.md).
# reach_feedback_trunk twist_bend: at slab heights the tool arm ends straight 2-3 cm short of the point (no joint at
# a limit, its own step ~0); the trunk's bend and twist then join its step, within the last 5 cm of the target
# (workers/tie_points.py STALL_WITHIN_M). On session 8's model without training, 10 episodes at 0.10 m: 18 -> 29
# of 29 points tied, success 6 -> 10 of 10 ungated; gated 25 of 29, and no 15 s site stalls (docs/tie_by_tie.md).
# Adaptive height sampling (session 11, workers/height_sampling.py): half the episodes spread evenly over 0.05 m
# bins of height_range, half drawn in proportion to each bin's recent failure rate. Session 10's three seeds of
# this command (uniform heights) each failed in another band (0.05-0.10 m, 0.30-0.45 m, 1.50-1.55 m) while
# finishing >= 0.95 elsewhere (models/rebar_tie_points/NOTES.md).
height_sampling: {mode: adaptive, bin_m: 0.05, uniform_share: 0.5, ema: 0.05}
# Checkpoint selection (session 12, workers/training/selection.py): a candidate every 65,536 samples over the
# second half of the run; the one with the best lowest-height success on 16 x 8 validation episodes (heights and
# seeds no training or evaluation uses) ships. Session 11: the same runs resumed from 1.5 M to 3.1 M samples fell
# from 0.990 / 0.981 to 0.934 / 0.801 grid success; the last policy is one draw from a wandering trajectory.
selection: {every: 65536, start: 0.5, bins: 16, episodes: 8, seed: 30000000}
preset: fast8
