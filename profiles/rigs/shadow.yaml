# Reference real rig: Shadow Dexterous Hand + BioTac SP, FSR pads on an Arduino Nano, UR-10 arm.
# Every controller constant (docs/method.md) is set here; a key left out takes its one default in
# graspctl/control/params.py. `graspctl profiles validate` checks a file and lists every problem.
schema_version: 1
name: shadow
backend: shadow
description: "Reference real rig: Shadow Dexterous Hand + BioTac SP + FSR pads on an Arduino Nano + UR-10"
control:
  tick_hz: 100.0
  pregrasp_thumb_base_deg: 70.0
  settle_s: 0.5
  tare: {samples: 50, window_counts: 200.0, normalisation: signed, max_spread_counts: 25.0,
         max_offset_counts: 60.0, idle_pdc_counts: 2540.0, electrode_top_k: 4,
         timeout_s: 5.0}
  contact: {fsr_contact_force_n: 0.3, step_deg: 0.5, timeout_s: 8.0}
  wrap: {bezier_k1: 3.0, bezier_k2: 2.0, theta_min_deg: 0.05, theta_max_deg: 1.0,
         tau_termination: 0.1, channel: pdc, timeout_s: 10.0, squeeze_deg: 0.0}
  # threshold (S/s, unclipped PDC signal): stable 10 s holds of the simulated bottle (seeds 0-2,
  # 5 fingers, 445 window pairs) gave |slope change| p99 0.21-0.30, max 0.45; 1.0 clears that
  # noise floor twice over. Re-measure on a real rig with `graspctl analyze`.
  # pattern_threshold 2.0 S/s: on public BioTac SP recordings (BioTacSP-DoS, electrodes only,
  # 262 slips in six directions, 44 stable touches) pattern_shift found 88 % of slips with 5 %
  # false alarms (balanced accuracy 0.916), the slope rule on electrodes 72 % with 5 % (0.836);
  # docs/slip.md. So the real rig watches the electrode pattern; the paper's slope rule
  # (method: slope) stays one line away.
  slip: {window_s: 0.1, method: pattern_shift, channel: pdc, threshold: 1.0, min_samples: 3,
         clip_signal: false, pattern_threshold: 2.0, vibration_threshold: 3.0e+5,
         load_floor: 0.5, fusion_votes: 2}
  lift: {height_m: 0.12, speed_mps: 0.03, compensation_gain_deg: 2.0,
         compensation_max_step_deg: 4.0, pause_on_slip_s: 0.0, height_tolerance_m: 0.001,
         timeout_s: 30.0}
  hold: {duration_s: 10.0, min_fingers_in_contact: 2}
  safety: {force_ceiling_n: 15.0, pdc_ceiling_counts: 1200.0, max_lead_deg: 15.0}
hand:
  fingers:
    ff: {contact_joint: rh_FFJ3, wrap_joints: [rh_FFJ2, rh_FFJ1]}
    mf: {contact_joint: rh_MFJ3, wrap_joints: [rh_MFJ2, rh_MFJ1]}
    rf: {contact_joint: rh_RFJ3, wrap_joints: [rh_RFJ2, rh_RFJ1]}
    lf: {contact_joint: rh_LFJ3, wrap_joints: [rh_LFJ2, rh_LFJ1]}
    # tip_stop: THJ2 moves the thumb's middle/distal phalanges, distal to its FSR pad, so the pad
    # cannot see the contact THJ2 makes; stop on the tip's BioTac instead of pushing to the limit.
    # (The sim rig uses THJ5 as the thumb's contact joint; not yet tried on the real hand.)
    th: {contact_joint: rh_THJ2, wrap_joints: [rh_THJ1], tip_stop: true,
         pregrasp_deg: {rh_THJ4: 70.0, rh_THJ5: 0.0}}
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
serial:
  port: /dev/ttyUSB0
  baud: 1000000
  timeout_s: 1.0
