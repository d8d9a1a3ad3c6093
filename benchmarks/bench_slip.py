"""Slip detector variants scored offline: simulated trial logs against truth, real recordings.

Replays recorded trial logs (``graspctl batch --out-dir DIR`` keeps one per trial) through each
detector variant (graspctl.analysis.replay: the controller's own detector objects on the logged
frames) and scores the alarms against the simulator's truth (graspctl.analysis.scoring), inside
the detector's remit -- each attempt's lift and hold, where the controller watches -- and over
the whole trial for comparison. Columns:

- ``recall``: slides over 2 mm found, in the remit (``all``: over the whole trial, wrap and
  retries' releases included, which no detector is asked to see);
- ``FA/hold``: alarms matching no slide, per lift-and-hold span; ``no-motion``: those of them
  with no slip at all within 0.2 s (the rest are at slips shorter than 2 mm); ``FA/stable``:
  alarms in holds without any true slide, per such hold; ``ms``: the median time from a found
  slide's start to its first alarm (negative: an alarm up to the 0.2 s tolerance before it);
- ``drops``: drops while lifted or held, ``warned``: alarmed >= 200 ms before, ``lead``: the
  first alarm's lead (s) per drop.

With ``--dos DIR`` (the ``csvs`` folder of the public BioTacSP-DoS recordings: BioTac SP
electrodes at ~100 Hz, six slip directions and stable touches, 3 s each; Zapata-Impata, Gil,
Torres, Sensors 19(3):523, 2019) each variant that can run on electrodes alone is also scored as
a classifier, one sequence = one decision (any alarm = slip), as balanced accuracy.

Offline replay cannot show the closed loop: live, each alarm tightens the finger, and the frames
after it are those of the tightened grip (fewer later slips, perhaps no drop). Not a test: the
figures are measurements; the seeds of the logs are in their names.

Usage::

    .venv/bin/graspctl batch --objects all --seeds $S-$((S+1)) --workers 1 --out-dir /tmp/a
    .venv/bin/python benchmarks/bench_slip.py /tmp/a [--dos PATH/TO/BioTacSP-DoS/csvs]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from graspctl.analysis.replay import LoggedTrial  # noqa: E402
from graspctl.analysis.scoring import RemitSpan, remit_spans, score  # noqa: E402
from graspctl.control.params import SlipParams, TareParams  # noqa: E402
from graspctl.recording.reader import ArmSeries, TruthSeries, open_log  # noqa: E402

LEAD_TARGET_S = 0.2


def variants(base: SlipParams) -> dict[str, SlipParams]:
    """The detector variants of issue 11, each a profile's ``slip`` block (on ``base``)."""
    r = dataclasses.replace
    base_logged = base
    # Each variant names its own cues: none of the profile's extra cues carry over (the sim
    # profile's onset cue and immediate ringing did, silently, once they were on in it).
    base = r(base, ringing_dose=0.0, ringing_immediate=False, onset_dose=0.0, from_rest=False,
             drift_threshold=0.0, drift_rise=0.0, sustain_floor=0.0)  # fmt: skip
    out = {
        "paper (slope, both)": r(base, method="slope", channel="pdc", direction="both",
                                 confirm_windows=0, confirm_slope=0.0, threshold=1.0),
        "slope falling+confirm": r(base, method="slope", channel="pdc", direction="falling",
                                   confirm_windows=1, confirm_slope=1.0, threshold=1.0),
        "load_compensated": r(base, method="load_compensated", channel="pdc",
                              direction="falling", confirm_windows=1, confirm_slope=1.0,
                              threshold=1.0),
        "pattern_shift 2": r(base, method="pattern_shift", pattern_threshold=2.0,
                             confirm_windows=0),
        "pattern_shift 4": r(base, method="pattern_shift", pattern_threshold=4.0,
                             confirm_windows=0),
        "vibration 3e5": r(base, method="vibration", vibration_threshold=3e5, confirm_windows=0),
        "fusion 2of3": r(base, method="fusion", channel="pdc", direction="falling",
                         threshold=2.0, pattern_threshold=4.0, vibration_threshold=3e5,
                         fusion_votes=2, confirm_windows=0),
        "fusion 2of3 (p2)": r(base, method="fusion", channel="pdc", direction="falling",
                              threshold=2.0, pattern_threshold=2.0, vibration_threshold=3e5,
                              fusion_votes=2, confirm_windows=0),
    }  # fmt: skip
    slope_fc = out["slope falling+confirm"]
    for dose in (1e4, 3e4, 1e5):
        out[f"slope f+c, ringing {dose:.0e}"] = r(slope_fc, ringing_dose=dose, ringing_floor=100.0)
    out["pattern_shift 2, ringing 3e4"] = r(out["pattern_shift 2"], ringing_dose=3e4,
                                            ringing_floor=100.0)  # fmt: skip
    # The lift-start cues (docs/slip.md, "Slides at the lift start"), beside the sim profile's
    # slope rule and ringing at 2e4.
    ring = r(slope_fc, ringing_dose=2e4, ringing_floor=100.0)
    out["slope f+c, ring 2e4, from_rest"] = r(ring, from_rest=True)
    for dose in (5e2, 1e3, 2e3):
        out[f"slope f+c, ring 2e4, onset {dose:.0e}"] = r(ring, onset_dose=dose,
                                                           onset_confirm_slope=2.0)  # fmt: skip
    out["slope f+c, ring 2e4 now"] = r(ring, ringing_immediate=True)
    for dose in (2e3, 4e3, 8e3):
        out[f"slope f+c, ring 2e4 now, onset {dose:.0e}"] = r(ring, ringing_immediate=True,
                                                               onset_dose=dose)  # fmt: skip
    out["profile (as logged)"] = base_logged
    # The hold's load cue (docs/slip.md, "Pull test"): the logged profile with it off and at
    # three thresholds (0.55 ships). Offline it restarts at the logged tightens, the live ones.
    for thr in (0.0, 0.45, 0.55, 0.75):
        out[f"profile, drift {thr:g}"] = r(base_logged, drift_threshold=thr, drift_rise=0.0)
    # and its rise rule (docs/slip.md, "The load cue's rise"; 2.5 ships) at 0.55
    for rise in (2.0, 2.5, 3.5):
        out[f"profile, drift 0.55, rise {rise:g}"] = r(base_logged, drift_threshold=0.55,
                                                        drift_rise=rise)  # fmt: skip
    # The sustained-ringing cue (docs/slip.md, "Sustained ringing"; 1000 from 0.7 s ships): the
    # logged profile without it, and with it waiting less or more into the lift.
    out["profile, sustain off"] = r(base_logged, sustain_floor=0.0)
    for after in (0.0, 0.5, 0.7, 1.0):
        out[f"profile, sustain 1e3 from {after:g} s"] = r(base_logged, sustain_floor=1e3,
                                                          sustain_after_s=after)  # fmt: skip
    return out


@dataclasses.dataclass
class Loaded:
    name: str
    trial: LoggedTrial
    truth: TruthSeries
    arm: ArmSeries | None
    remit: list[RemitSpan]


def load(dirs: list[Path]) -> tuple[list[Loaded], SlipParams, TareParams]:
    from graspctl.analysis.params import log_params

    out: list[Loaded] = []
    base: tuple[SlipParams, TareParams] | None = None
    for d in dirs:
        for p in sorted(d.glob("*.mcap")):
            with open_log(p) as log:
                truth = log.truth()
                trial, _why = LoggedTrial.from_log(log)
                if truth is None or trial is None:
                    continue
                if base is None:
                    lp = log_params(log.metadata, str(p))
                    base = (lp.slip, lp.tare)
                spans = remit_spans(trial.events, log.time_range_ns[1])
                out.append(Loaded(p.name, trial, truth, log.arm(), spans))
    if base is None:
        raise SystemExit(
            "no simulated trial log with truth and a lift in " + ", ".join(map(str, dirs))
        )
    return out, base[0], base[1]


def evaluate(logs: list[Loaded], sp: SlipParams, tare: TareParams) -> dict[str, Any]:
    tot: dict[str, Any] = dict(eps=0, det=0, eps_all=0, det_all=0, fa=0, minor=0, spans=0,
                               stable=0, fa_stable=0, leads=[], delays=[])  # fmt: skip
    for lg in logs:
        dets = [e.stamp_ns for e in lg.trial.detect(sp, tare)]
        sc = score(dets, lg.truth, lg.arm, remit=lg.remit)
        tot["eps"] += len(sc.episodes)
        tot["det"] += sc.detected
        tot["eps_all"] += sc.episodes_all
        tot["det_all"] += sc.detected_all
        tot["fa"] += sc.false_alarms
        tot["minor"] += sc.alarms_on_minor_slips
        tot["spans"] += len(sc.remit or ())
        tot["stable"] += sc.stable_holds
        tot["fa_stable"] += sc.false_alarms_in_stable_holds
        tot["delays"] += [(fd - ep.start_ns) / 1e9 for ep, fd in
                          zip(sc.episodes, sc.first_detection_ns, strict=True) if fd is not None]  # fmt: skip
        if sc.drop_ns is not None:
            tot["leads"].append(sc.lead_time_s)
    return tot


def _r(a: int, b: int) -> str:
    return f"{a / b:.2f} ({a}/{b})" if b else "-"


def row(name: str, t: dict[str, Any]) -> str:
    spans = max(t["spans"], 1)
    leads = t["leads"]
    warned = sum(1 for x in leads if x is not None and x >= LEAD_TARGET_S)
    lead_s = ",".join("-" if x is None else f"{x:.2f}" for x in leads) or "-"
    fa_st = f"{t['fa_stable'] / t['stable']:.2f}" if t["stable"] else "-"
    delay = f"{1e3 * float(np.median(t['delays'])):.0f}" if t["delays"] else "-"
    return (
        f"{name:24s} {_r(t['det'], t['eps']):>15s} {_r(t['det_all'], t['eps_all']):>16s} "
        f"{t['fa'] / spans:8.2f} {(t['fa'] - t['minor']) / spans:9.2f} {fa_st:>9s} "
        f"{delay:>6s} {len(leads):5d} {warned:6d}  {lead_s}"
    )


def header() -> str:
    return (
        f"{'variant':24s} {'recall (remit)':>15s} {'recall (trial)':>16s} {'FA/hold':>8s} "
        f"{'no-motion':>9s} {'FA/stable':>9s} {'ms':>6s} {'drops':>5s} {'warned':>6s}  lead s"
    )


# --------------------------------------------------------------- real BioTac SP recordings ---


def dos_sequences(root: Path) -> list[tuple[str, np.ndarray]]:
    """(class folder, electrodes (N, 24)) per CSV of the BioTacSP-DoS ``csvs`` folder."""
    seqs = []
    for cls in sorted(p for p in root.iterdir() if p.is_dir()):
        for f in sorted(cls.glob("*.csv")):
            seqs.append((cls.name, np.loadtxt(f, delimiter=",", skiprows=1, ndmin=2)))
    if not seqs:
        raise SystemExit(f"{root}: no class folders with CSV files (give the dataset's csvs/)")
    return seqs


def dos_alarms(e: np.ndarray, sp: SlipParams, tare: TareParams, rate_hz: float = 100.0) -> int:
    """Slip events on one electrodes-only sequence, as ``graspctl analyze`` of its import sees
    it: tared on its first ``tare.samples`` frames, windows from the first frame."""
    from graspctl.analysis.slopes import channel_signal, cue_inputs
    from graspctl.control.slip import slip_events, window_slopes
    from graspctl.control.slip_cues import cue_events
    from graspctl.control.tare import TareBaseline
    from graspctl.frames import SHADOW_ABSENT_PDC
    from graspctl.recording.series import BioTacSeries

    n = e.shape[0]
    t = np.round(np.arange(n) * 1e9 / rate_hz).astype(np.int64)
    z = np.zeros(n, dtype=np.int32)
    s = BioTacSeries("ff", t, np.full(n, SHADOW_ABSENT_PDC, np.int32), z, z,
                     e.astype(np.int32), t, np.full(n, 2000.0), np.zeros(0, np.int32),
                     np.zeros(n + 1, np.int64))  # fmt: skip
    k = min(tare.samples, n)
    nan24 = np.full(e.shape[1], math.nan)
    b = TareBaseline("ff", math.nan, math.nan, e[:k].mean(axis=0), nan24, math.nan, math.nan, k)
    if sp.method == "slope":
        tt, x = channel_signal(s, b, sp.channel, tare, sp.clip_signal, pdc_means_sensor=False)
        w = window_slopes(tt, x, sp.window_s, sp.min_samples, 0)
        ev = slip_events(w, sp.threshold, "ff", sp.channel, sp.window_s, sp.direction,
                         sp.confirm_windows, sp.confirm_slope,
                         rest_origin_ns=0 if sp.from_rest else None)  # fmt: skip
        return sum(1 for v in ev if v.stamp_ns <= int(tt[-1]))
    tt, x, p, v = cue_inputs(s, b, sp, tare, pdc_means_sensor=False)
    return len(cue_events(tt, x, p, v, finger="ff", params=sp, origin_ns=0))


def dos_row(name: str, seqs: list[tuple[str, np.ndarray]], sp: SlipParams, tare: TareParams) -> str:
    hit: dict[str, list[bool]] = {}
    for cls, e in seqs:
        hit.setdefault(cls, []).append(dos_alarms(e, sp, tare) > 0)
    slips = [x for c, r in hit.items() if c != "t" for x in r]
    tpr = float(np.mean(slips)) if slips else math.nan
    fpr = float(np.mean(hit.get("t", [math.nan])))
    per = " ".join(f"{c}:{np.mean(r):.2f}" for c, r in hit.items())
    return f"{name:24s} {tpr:6.3f} {fpr:6.3f} {(tpr + 1 - fpr) / 2:7.3f}   {per}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("logs", nargs="*", type=Path, help="folders of simulated trial logs")
    ap.add_argument("--dos", type=Path, help="BioTacSP-DoS csvs/ folder (real recordings)")
    ap.add_argument("--only", action="append", help="run only the variants naming this (repeat)")
    args = ap.parse_args()
    tare = TareParams()
    base = SlipParams()
    if args.logs:
        logs, base, tare = load(args.logs)
        n_spans = sum(len(lg.remit) for lg in logs)
        print(f"{len(logs)} simulated trials ({n_spans} lift-and-hold spans) from "
              f"{', '.join(map(str, args.logs))}; their seeds are in the log names")  # fmt: skip
        print(header())
        for name, sp in variants(base).items():
            if args.only and not any(o in name for o in args.only):
                continue
            print(row(name, evaluate(logs, sp, tare)), flush=True)
    if args.dos:
        from graspctl.profiles import load_rig

        seqs = dos_sequences(args.dos)
        rig = load_rig("shadow").control
        print(f"\nreal BioTac SP recordings: {len(seqs)} sequences, electrodes only; "
              "the shadow profile's tare, channel electrodes")  # fmt: skip
        print(f"{'variant':24s} {'slips':>6s} {'FA':>6s} {'b.acc':>7s}   per class (t: stable)")
        for name, sp in variants(rig.slip).items():
            if args.only and not any(o in name for o in args.only):
                continue
            if sp.method == "vibration":
                continue  # no PAC in these recordings
            sp = dataclasses.replace(sp, channel="electrodes")
            print(dos_row(name, seqs, sp, rig.tare), flush=True)
        # electrodes only: the channel too (a pdc channel would drop every frame)
        print(dos_row("shadow profile", seqs, dataclasses.replace(rig.slip, channel="electrodes"),
                      rig.tare))  # fmt: skip


if __name__ == "__main__":
    main()
