"""Generate the golden logs once; they are then frozen (committed) and never regenerated.

The reader must keep reading these files as they are, as mcap's conformance files serve its
readers: a change to the writer, the schemas or the reader that breaks them is a format break.
What each file holds is computed here from the *input* (the frames fed to the recorder), not
by reading the file back, and stored in ``expected.json``; tests/recording/test_golden.py
compares the reader's output with it.

    .venv/bin/python tests/recording/golden/make_golden.py        # format-2 files only
    .venv/bin/python tests/recording/golden/make_golden.py --v1   # what made format 1 (needs
                                                                   # the writer of c8fa505)

Without ``--v1`` only the format-2 files are (re)written and added to ``expected.json``; the
format-1 files below were made by this script at commit c8fa505 and stay frozen (today's writer
writes format 2 and cannot remake them).

Files (a few KB each: a short two-finger trial at reduced rates):

- ``trial.mcap``: every channel (BioTac, FSR, joints, hand/arm command, arm state, truth,
  CDR controller state with ``attempt``, events, baseline, outcome), closed normally;
- ``trial_pre_attempt.mcap``: the same trial with the ControllerState definition as graspctl
  wrote it before the ``attempt`` field (the reader decodes with the log's own schema);
- ``json_states.mcap``: controller state as JSON dicts (synthetic logs, older graspctl);
- ``truncated.mcap``: the trial cut off mid-chunk without a summary (a crash), 3 chunks whole;
- ``trial_v2.mcap``, ``json_states_v2.mcap``: format 2 (issue 13: profile ros2, all CDR,
  /rh/tactile BiotacAll, frame_ids, wall-clock log times) of ``trial`` and ``json_states``.
"""

from __future__ import annotations

import json
import math
import struct
import sys
from collections import Counter
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent

SCENARIO = {
    "duration_s": 0.5,
    "tick_hz": 40.0,
    "biotac_hz": 40.0,
    "pac_hz": 160.0,
    "fsr_hz": 80.0,
    "settle_s": 0.05,
    "contact_s": 0.1,
    "lift_s": 0.3,
    "fingers": ("ff", "th"),
    "tare_samples": 3,
    "seed": 3,
}


def _states(ticks: list[Any]) -> list[Any]:
    """A ControllerState object per tick, deterministic, covering every field kind."""
    from graspctl.control.grasp import ControllerState, FingerState, FingerStatus, Outcome, Phase
    from graspctl.control.tare import HandBaseline, compute_baseline

    first = {
        f: [fr for tk in ticks[:4] for fr in tk.biotac if fr.finger == f] for f in ("ff", "th")
    }
    baseline = HandBaseline({f: compute_baseline(frs) for f, frs in first.items()})
    out = []
    n = len(ticks)
    for k, tk in enumerate(ticks):
        phase = Phase.WRAP if k < n // 2 else Phase.LIFT if k < n - 1 else Phase.DONE
        fingers = {
            f: FingerState(
                status=FingerStatus.WRAPPING if (k + i) % 3 else FingerStatus.TIP_CONTACT,
                s=0.01 * k + 0.1 * i,
                fsr_force_n=0.05 * k,
                slope=None if k < 5 else 0.25 * (k % 4) - 0.5,
                slip=k % 7 == i,
                contact_time_ns=None if k < 3 else 75_000_001 + i,
                tip_contact_time_ns=None if k < 8 else 2**41 + i,
                contact_target_rad=0.1 * i,
                j0_target_rad=0.01 * k,
                j0_measured_rad=0.009 * k,
                pdc_above_baseline=None if k < 2 else 3.5 * k,
                at_force_ceiling=k > n - 4,
                n_slips=k // 7,
                n_tightens=k // 9,
            )
            for i, f in enumerate(("ff", "th"))
        }
        out.append(
            ControllerState(
                stamp_ns=tk.stamp_ns,
                phase=phase,
                outcome=Outcome.SUCCESS if phase is Phase.DONE else None,
                fingers=fingers,
                arm_target_m=0.12,
                phase_started_ns=tk.stamp_ns - 1000,
                baseline=baseline if k >= 4 else None,
                targets_rad=dict(tk.hand.targets_rad),
                reason="held" if phase is Phase.DONE else None,
                lift_started_ns=None if phase is Phase.WRAP else 1_000_000_001,
            )
        )
    return out


def _feed(rec: Any, ticks: list[Any], states: list[Any] | None, stop_ns: int | None = None) -> None:
    for k, tk in enumerate(ticks):
        if stop_ns is not None and tk.stamp_ns > stop_ns:
            return
        rec.biotac(tk.biotac)
        for fr, fo in tk.fsr:
            rec.fsr(fr, fo)
        rec.joints(tk.joints)
        rec.hand_command(tk.hand)
        rec.arm_command(tk.arm_cmd)
        rec.arm(tk.arm)
        rec.controller_state(tk.stamp_ns, states[k] if states is not None else tk.state)
        for ev in tk.events:
            rec.event(*ev)
        if tk.truth is not None:
            rec.truth(tk.truth)


def _expected(
    ticks: list[Any], states: list[Any] | None, stop_ns: int | None = None
) -> dict[str, Any]:
    """What the reader must return, from the input frames."""
    tks = [tk for tk in ticks if stop_ns is None or tk.stamp_ns <= stop_ns]
    bt: dict[str, dict[str, Any]] = {}
    for tk in tks:
        for fr in tk.biotac:
            d = bt.setdefault(fr.finger, {"n": 0, "pdc_sum": 0, "pac_sum": 0, "el_sum": 0})
            d["n"] += 1
            d["pdc_sum"] += fr.pdc
            d["pac_sum"] += int(fr.pac.sum())
            d["el_sum"] += int(fr.electrodes.sum())
    for f, d in bt.items():
        frs = [fr for tk in tks for fr in tk.biotac if fr.finger == f]
        d["first_stamp_ns"], d["last_stamp_ns"] = frs[0].stamp_ns, frs[-1].stamp_ns
    fsr = [fr for tk in tks for fr, _ in tk.fsr]
    events = [(e[0], e[1], e[2]) for tk in tks for e in tk.events]
    out: dict[str, Any] = {
        "biotac": bt,
        "fsr": {"n": len(fsr), "counts_sum": sum(sum(fr.counts.values()) for fr in fsr)},
        "arm": {"n": len(tks), "height_sum": sum(tk.arm.height_m for tk in tks)},
        "joints": {"n": len(tks)},
        "truth": {"n": sum(tk.truth is not None for tk in tks)},
        "events": events,
        "n_states": len(tks),
    }
    if states is not None:
        sts = states[: len(tks)]
        out["phases"] = dict(Counter(s.phase.value for s in sts))
        out["s_sum"] = sum(fs.s for s in sts for fs in s.fingers.values())
        out["n_slips_last"] = {f: fs.n_slips for f, fs in sts[-1].fingers.items()}
        out["tip_contact_last"] = {f: fs.tip_contact_time_ns for f, fs in sts[-1].fingers.items()}
        out["attempt"] = sorted({getattr(s, "attempt", 1) for s in sts})
    return out


def main() -> None:
    from graspctl.recording import schemas as S
    from graspctl.recording import synth
    from graspctl.recording.writer import TrialRecorder

    sc = synth.Scenario(**SCENARIO)  # type: ignore[arg-type]
    ctl = synth.ScriptedController(sc)
    ticks = []
    for tk in synth.ticks(sc):
        ctl.step(tk)
        ticks.append(tk)
    states = _states(ticks)
    meta = synth.metadata(sc, "golden-bottle")
    expected: dict[str, Any] = {}
    kw: dict[str, Any] = {"threaded": False, "flush_interval_s": 0.1}

    def write(name: str, sts: list[Any] | None) -> None:
        rec = TrialRecorder(HERE / name, meta, **kw)
        rec.open()
        _feed(rec, ticks, sts)
        rec.close("success", {"held": True})
        expected[name] = _expected(ticks, sts)
        expected[name]["message_counts"] = dict(rec.message_counts)  # the writer's count

    if "--v1" not in sys.argv:
        path = HERE / "expected.json"
        expected = json.loads(path.read_text())
        write("trial_v2.mcap", states)
        write("json_states_v2.mcap", None)
        path.write_text(json.dumps(expected, indent=1, sort_keys=True) + "\n")
        return
    write("trial.mcap", states)
    write("json_states.mcap", None)
    # the ControllerState definition before `attempt`, as older graspctl wrote it
    new_def = S.DEFINITIONS[S.CONTROLLER_STATE]
    S.DEFINITIONS[S.CONTROLLER_STATE] = "".join(
        line + "\n" for line in new_def.splitlines() if not line.startswith("uint32 attempt")
    )
    S.schema_text.cache_clear()
    S.slots.cache_clear()
    write("trial_pre_attempt.mcap", states)
    S.DEFINITIONS[S.CONTROLLER_STATE] = new_def
    S.schema_text.cache_clear()
    S.slots.cache_clear()
    expected["trial_pre_attempt.mcap"]["attempt"] = [1]  # what the reader reports for it
    # a crash: chunks written up to ~0.3 s, then half of the next chunk's bytes
    stop = 300_000_000
    path = HERE / "truncated.mcap"
    rec = TrialRecorder(path, meta, **kw)
    rec.open()
    _feed(rec, ticks, states, stop_ns=stop)
    written = dict(rec._enc.counted)  # the recorder's own count of what is on disk
    size = path.stat().st_size
    rec.close("success", {})
    data = path.read_bytes()
    pos = size
    op, ln = struct.unpack_from("<BQ", data, pos)
    while op != 0x06:  # new schema / channel records (the outcome's) come first
        pos += 9 + ln
        op, ln = struct.unpack_from("<BQ", data, pos)
    tail = data[size : pos + 9 + ln // 2]  # ... then half of the last Chunk record
    path.write_bytes(data[:size] + tail)
    expected["truncated.mcap"] = {"message_counts": written, "bytes": size + len(tail)}
    (HERE / "expected.json").write_text(json.dumps(expected, indent=1, sort_keys=True) + "\n")
    for p in sorted(HERE.glob("*.mcap")):
        print(f"{p.name}: {p.stat().st_size} bytes")
    if not all(math.isfinite(v["arm"]["height_sum"]) for k, v in expected.items() if "arm" in v):
        sys.exit("non-finite expected values")


if __name__ == "__main__":
    main()
