# Simulated reference rig (MuJoCo): Shadow-kinematics hand, BioTac SP, FSR pads, lifting arm.
# Every controller constant (docs/method.md) is set here; a key left out takes its one default in
# graspctl/control/params.py. `graspctl profiles validate` checks a file and lists every problem.
schema_version: 1
name: sim
backend: sim
description: Simulated Shadow hand + BioTac SP + FSR pads on a lifting arm (MuJoCo)
control:
  tick_hz: 100.0
  pregrasp_thumb_base_deg: 70.0
  settle_s: 0.5
  tare: {samples: 50, window_counts: 200.0, normalisation: signed, max_spread_counts: 25.0,
         max_offset_counts: 60.0, idle_pdc_counts: 2540.0, electrode_top_k: 4,
         timeout_s: 5.0}
  # stall_s: a contact joint held at the full lead this long is blocked off its FSR pad (e.g. the
  # thumb touching with its tip): stop it, do not push at full torque until the timeout.
  contact: {fsr_contact_force_n: 0.3, step_deg: 0.5, timeout_s: 8.0, stall_s: 0.2}
  wrap: {bezier_k1: 3.0, bezier_k2: 2.0, theta_min_deg: 0.05, theta_max_deg: 1.0,
         tau_termination: 0.1, channel: pdc, timeout_s: 10.0,
         # squeeze_deg: stopping at S = tau leaves ~0.1-0.5 N per tip, below the m*g/(2*mu) a
         # lift needs; a lead of about half the servo range (full torque at max_lead_deg) grips.
         squeeze_deg: 8.0,
         # settle_s: the grip held 0.25 s after the last finger stops, before the lift: the
         # last fingers' squeeze builds first. Paired on the ten and the dev set (seeds
         # 168280, 531071, 602834 and 240501, 962305, 497752, 523587; 182 trials): the same
         # successes; slides over 2 mm 120 -> 115, missed 11 -> 6, stable-hold false alarms
         # 2 in 77 -> 3 in 79 (docs/slip.md, "The grip's settle").
         settle_s: 0.25}
  # threshold (S/s, unclipped PDC signal): stable 10 s holds of the simulated bottle (seeds 0-2,
  # 5 fingers, 445 window pairs) gave |slope change| p99 0.21-0.30, max 0.45; 1.0 clears that
  # noise floor twice over. Re-measure on a real rig with `graspctl analyze`.
  # direction falling: only a signal being released is slip (loading at the lift onset is not);
  # 20 random-seed trials: 5.5 -> 2.4 false alarms per trial, recall of > 2 mm slides 28/28.
  # confirm_windows 1, confirm_slope 1.0: the window after the change must still fall faster
  # than 1 S/s (a grip settling at the lift onset kinks once and levels off; a slide keeps
  # releasing). Offline on 12 logs (seeds 77785-77786, the ten): false alarms 90 -> 17, slides
  # after the lift found 20/25 -> 18/25, the drop's lead 2.7 -> 2.3 s.
  # method: offline (41 random-seed logs replayed, scored in the lift and hold) pattern_shift at
  # 4 S/s found more slides (0.95 vs 0.68) with more false alarms (0.32 vs 0.11 per hold); in
  # closed loop (the detector's alarms tighten the fingers; the ten, seeds 1952-1953, 20 trials
  # each) slope found 27 of 29 slides with 1 false alarm, pattern_shift 26 of 29 with 7, the
  # same 17/20 grasps held. So the simulated rig keeps the slope rule (docs/slip.md).
  # ringing_dose 2e4 counts^2 s: beside the slope rule, a run of PAC ringing (first difference
  # above ringing_floor 100 counts^2) that reaches this dose is slip at once (short fingertip
  # slides, which the confirmation window missed). Offline on 166 random-seed logs (the ten and
  # the dev set; docs/slip.md) recall 91/98 -> 93/98, false alarms in stable holds 0 -> 3/81;
  # lower doses found more (96/98 at 4e3) at up to 0.2 per stable hold. Closed loop (bench_quality,
  # 84 trials, seeds 635561, 962898, 657735) the same as without it: 48/57 vs 48/58, 0/35.
  # ringing_immediate: the ringing cue alarms at the frame that reached its dose, not when its
  # window closes: offline on 127 fresh-seed logs of the ten and the dev set (seeds 461881,
  # 92386, 129768, 888047, 382938) the same 90/94 slides and 0.05 false alarms per stable hold,
  # the median first alarm 60 ms after a slide's start instead of 110; closed loop (bench_quality,
  # 84 trials, seeds 375433, 283787, 926178) 45/50 slides and 2/41 stable-hold alarms both, the
  # delay 150 -> 70 ms (docs/slip.md, "Slides at the lift start"). onset_dose (the lift-onset cue)
  # stayed off then: +1 slide for +2 false alarms, and the same closed loop as without it (dev
  # set, seeds 399648, 527345). On at 2e3 since: offline on 199 tuning trials of the ten and the
  # dev set (17 seeds, docs/slip.md) recall 141/151 -> 143/151 for 0.05 -> 0.07 false alarms
  # per stable hold; closed loop (seeds 202475, 833662 the ten, 255750 dev; 36 trials) a
  # football lost with 0.14 s of warning held instead (the ten 20/20 vs 19/20 first try, dev
  # 14/16 both), slides found 20/22 -> 20/21, stable holds with a false alarm 0/16 -> 1/16.
  slip: {window_s: 0.1, method: slope, channel: pdc, threshold: 1.0, min_samples: 3,
         clip_signal: false, direction: falling, confirm_windows: 1, confirm_slope: 1.0,
         pattern_threshold: 4.0, vibration_threshold: 3.0e+5, load_floor: 0.5, fusion_votes: 2,
         ringing_dose: 2.0e+4, ringing_floor: 100.0, ringing_immediate: true,
         from_rest: false, onset_dose: 2000.0,
         # drift_threshold: the hold's load cue, each finger against its pattern 1 s before,
         # the fingers pooled (docs/slip.md, "Pull test"). Under a 4 N/s pull it warned >= 200
         # ms before 29 of 30 drops of the ten (seeds 26843, 730294, 501559, 937410; off: 20 of
         # 33) and 35 of 43 of the dev set (127935, 624289, 926402). The stillest pooled hold
         # moved 0.27 in a second (233 holds of the ten and dev); at 0.45 one of 78 unpulled
         # trials alarmed (a dev box, seed 524840), at 0.55 one of 78 (895900, 930726, 308124;
         # dev 240610, 679060, 57673: a dev cube whose thumb's pattern jumped from the start).
         drift_threshold: 0.55, drift_lag_s: 1.0, drift_settle_s: 0.2,
         # drift_rise: the same cue also alarms once its pooled distance has tripled (2.5x) over
         # 0.5 s, at 0.15 or more, two windows running: small objects held by two or three
         # fingers dropped under the pull 0.1-0.5 s after such a rise, with the pooled distance
         # still under half the threshold (docs/slip.md, "Pull test", sixteenth session).
         drift_rise: 2.5, drift_rise_floor: 0.15, drift_rise_lag_s: 0.5, drift_rise_windows: 2,
         sustain_floor: 1000.0, sustain_s: 0.3, sustain_fraction: 0.9, sustain_after_s: 0.7}
  # compensation_refractory_s off. At 0.15 s (a slip on another finger that soon after a
  # tighten logged, not compensated) it stopped a tightening cascade (bottle, seed 796729: 10
  # false alarms in one stable hold, 3 with it) and changed no outcome on 240 paired trials of
  # the ten and the held-out set (stable-hold false alarms 16 -> 9 in 94 holds), but on the
  # dev set it lost a heavy tin that slid on every finger at once: one finger tightened per
  # 0.15 s was too slow (docs/slip.md, "Tightening cascades").
  # compensation_spread: a finger's tighten is shared (half its step, once a tick) by the other
  # watched fingers of the row, never the thumb, so the row presses the object into the thumb
  # instead of pushing it off the neighbours (docs/slip.md, "Shared tightening"). Paired runs,
  # off against on: the ten (seeds 725068, 88688, 584514, 761176, 398995, 417961 and 862113,
  # 48305, 896819, 185045, 370833, 373365) identical outcomes, stable-hold false alarms 13 -> 9
  # in 43; five cascade bottles 41 alarms -> 5; dev (377390, 440036, 467240, 174819 and 406637,
  # 323473, 244815, 78237) -1 then +2 trials; the held-out set afterwards (735370, 622539, 39283)
  # identical.
  lift: {height_m: 0.12, speed_mps: 0.03, compensation_gain_deg: 2.0,
         compensation_max_step_deg: 4.0, compensation_refractory_s: 0.0,
         compensation_spread: 0.5, pause_on_slip_s: 0.0,
         height_tolerance_m: 0.001, timeout_s: 30.0}
  hold: {duration_s: 10.0, min_fingers_in_contact: 2}
  # PDC ceiling off (4095): the simulated PDC saturates 1260-1540 counts above its baseline
  # (1400 x gain 0.9-1.1), which a fingertip reaches at 2-3 N, so a ceiling of 1200 refused the
  # slip compensation of ordinary grips (113 of 305 alarms on the ten and the dev set, seeds
  # 756538, 592961, 625223, 198481, 843332, 56370, 79910; one hold drop 0.9 s after its refused
  # alarm). The lead limit bounds each finger's force; the FSR ceiling stays.
  safety: {force_ceiling_n: 15.0, pdc_ceiling_counts: 4095.0, max_lead_deg: 15.0}
  # Failures recognised from touch alone (empty fist, no contact, not lifted) and re-grasps from
  # the pre-grasp pose; retries: 0 is the paper's behaviour (failures only logged). retry_empty
  # off: a wrap with no finger in contact at all is not re-grasped (none of 46 such re-grasps
  # held on the ten and the dev set; docs/method.md, "Failures felt, and re-grasps").
  recovery: {retries: 2, curl_fraction: 0.6, lift_check_m: 0.02, load_kept_fraction: 0.5,
             release_s: 1.0, retry_empty: false}
hand:
  fingers:
    ff: {contact_joint: rh_FFJ3, wrap_joints: [rh_FFJ2, rh_FFJ1]}
    mf: {contact_joint: rh_MFJ3, wrap_joints: [rh_MFJ2, rh_MFJ1]}
    rf: {contact_joint: rh_RFJ3, wrap_joints: [rh_RFJ2, rh_RFJ1]}
    lf: {contact_joint: rh_LFJ3, wrap_joints: [rh_LFJ2, rh_LFJ1]}
    # Thumb: THJ5 (base rotation) is the contact joint: from the paper's pre-grasp (THJ4 = 70 deg
    # out of the palm, THJ5 = 0) it swings the thumb, its proximal FSR pad and its tip across
    # the palm towards the fingers (opposition, as in a Shadow/human power grasp). With THJ2
    # (the old contact joint; it moves only the middle/distal phalanges, never the pad) the thumb
    # stayed 26-49 mm above small objects and never touched a sphere. tip_stop: the thumb
    # usually meets the object with its tip, off the pad; it stops there (then grips with the
    # wrap's squeeze lead) instead of pushing at full lead to the joint limit, which is what
    # toppled the wine glass and pressed the tomato at 8 N in an earlier THJ5 try.
    th: {contact_joint: rh_THJ5, wrap_joints: [rh_THJ1], tip_stop: true,
         pregrasp_deg: {rh_THJ4: 70.0, rh_THJ5: 0.0}}
  # Palm down over a low object (approach top, docs/method.md): the thumb starts at the wrist
  # end of its THJ5 sweep, pointing down beside the object; the sweep then carries its tip along
  # the table-level arc into the object's near side, against the first finger coming down on
  # its far side. Swept on the tuna can only (random seeds, docs/sensors.md).
  top_pregrasp_deg: {rh_THJ4: 70.0, rh_THJ5: -60.0}
  # Grip "tips" (an object too big to wrap, picked by its size class like the approach; docs/
  # method.md, "Grip"): the first three fingers also stop at their fingertip's first touch
  # instead of flexing on and pushing it off the palm. Not the little finger: side-on its tip
  # meets the table at J3 ~22 deg. The dev set's heavy tin, soft ball and foam block side-on,
  # seeds 399323, 279401, 982011, 789366, 180344, 364411, 961422, 927564: 4 -> 8, 2 -> 7 and
  # 1 -> 3 of 8 first try. Not for every object: the jello box's fingertips meet its broad face
  # first, and stopped there it fell in the lift (docs/sensors.md, "Known gaps").
  tips_tip_stop: {ff: true, mf: true, rf: true}
  # Shadow Dexterous Hand joint ranges (Shadow documentation; docs/sensors.md). Every one of the
  # 21 joints needs its limits, also those no finger drives: the controller clamps every target.
  joint_limits:
    rh_FFJ1: {lower_deg: 0.0, upper_deg: 90.0}
    rh_FFJ2: {lower_deg: 0.0, upper_deg: 90.0}
    rh_FFJ3: {lower_deg: -15.0, upper_deg: 90.0}
    rh_FFJ4: {lower_deg: -20.0, upper_deg: 20.0}
    rh_MFJ1: {lower_deg: 0.0, upper_deg: 90.0}
    rh_MFJ2: {lower_deg: 0.0, upper_deg: 90.0}
    rh_MFJ3: {lower_deg: -15.0, upper_deg: 90.0}
    rh_MFJ4: {lower_deg: -20.0, upper_deg: 20.0}
    rh_RFJ1: {lower_deg: 0.0, upper_deg: 90.0}
    rh_RFJ2: {lower_deg: 0.0, upper_deg: 90.0}
    rh_RFJ3: {lower_deg: -15.0, upper_deg: 90.0}
    rh_RFJ4: {lower_deg: -20.0, upper_deg: 20.0}
    rh_LFJ1: {lower_deg: 0.0, upper_deg: 90.0}
    rh_LFJ2: {lower_deg: 0.0, upper_deg: 90.0}
    rh_LFJ3: {lower_deg: -15.0, upper_deg: 90.0}
    rh_LFJ4: {lower_deg: -20.0, upper_deg: 20.0}
    rh_THJ1: {lower_deg: -15.0, upper_deg: 90.0}
    rh_THJ2: {lower_deg: -30.0, upper_deg: 30.0}
    rh_THJ3: {lower_deg: -12.0, upper_deg: 12.0}
    rh_THJ4: {lower_deg: 0.0, upper_deg: 70.0}
    rh_THJ5: {lower_deg: -60.0, upper_deg: 60.0}
sim:
  timestep_s: 0.002
  impratio: 100.0
  noslip_iterations: 3
  biotac_rate_hz: 100.0
  pac_rate_hz: 2000.0
  fsr_rate_hz: 500.0
  loadcell_rate_hz: 80.0
  servo_torque_nm: 1.5
  arm_acceleration_mps2: 0.5  # the UR movel acceleration the real rig sends (ur.acceleration_mps2)
  pad_seed: 0  # the simulated FSR pads are fixed hardware; the trial seed moves the object
  noise: true
