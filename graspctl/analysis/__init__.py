"""Offline analysis of trial logs (reads recordings, never a rig): slip slopes and events with
the control core's detector, phase summary, replay, scoring against simulator truth, the
material cue, tables and plots. Entry point: :func:`graspctl.analysis.analyze.analyze_log`."""
