"""Control loop speed against bare physics, with logging on, and tick jitter under --realtime.

0. The whole simulated trial (real controller, every sensor at its native rate, no log) against
   bare ``mj_step`` for the same steps: the same model and seed, the trial's controls (every
   actuator's target and the lift's range, per tick) replayed with no sensor processing and no
   controller. Process CPU time (``time.process_time``: steadier than wall time on a shared
   machine), trial and bare replay alternated; prints each pair's ratio and their median (target
   <= 1.2x), and the trial's split: physics (inside the rig's step loop), the sensor pipeline
   (``_Engine.process``), the controller's steps, the FSR conversions and the rest (the trial
   loop, the rig's reads and commands), and the trial's overhead over its own physics, both
   timed in one run (the bare replay runs in another load window: the ratio to it swings
   more). Then each ``mj_step`` timed alone in both, to show where the physics' extra time
   goes. The sensor pipeline is the compiled one where numba is installed
   (``GRASPCTL_SIM_KERNEL=numpy``: the numpy one; same numbers either way).
   Measured on the 2-core shared dev VM (bottle, seed 0, 3 repeats a run, other simulations
   running; medians of runs, the ratio swings +-0.2 between runs): at 9d0dc7a 1.64x (physics
   1.15, sensors 0.25, controller 0.15, FSR 0.02, loop 0.08); side by side with the frame
   building in rig/sim/emit.py and fewer calls a tick (8222810), runs of 1.79/1.99/1.83x before
   (sensors 0.30/0.32/0.30) against 1.80/1.61/1.66x after (sensors 0.28/0.24/0.24). With
   MuJoCo's noslip pass on (832d50f: the physics ~35-70 % dearer) the same split at b4bc3ff was
   1.30x (1.30, 1.55, 1.21; physics 1.00, sensors 0.15, controller 0.09, FSR 0.01, loop 0.05).
   Issue 14's second pass (FSR readings and truth kept as rows, ``rig/sim/readers.py``: one
   FSR frame a tick instead of five and no truth frame without a log), alternated with the same
   tree with that pass's files at b4bc3ff (9e68d20, load 4-6 on the 2 cores): the whole trial's
   overhead over its own physics ((trial - physics) / physics, steadier than the ratio to a
   separate bare replay) 0.311, 0.283, 0.303 against 0.301, 0.289, 0.298: no change beyond
   the noise. Sensors went 0.143-0.151 -> 0.131-0.143, the loop 0.047-0.050 -> 0.054-0.061:
   the frames cost less than the per-tick calls around them, whose cost is mostly the caches
   the physics left cold. The ratio itself swung 1.09-1.40x across these runs (physics 0.87-
   1.10 of bare): it cannot resolve changes of this size.
   Issue 14's fifth pass (the controller's per-finger loops one call for the hand each,
   control/finger.py; fewer calls in the rig's reads and commands; emit.biotac_frames' zips
   not strict), alternated with f336e10, two rounds each time, load 5-7: the overhead over its
   own physics 0.333, 0.365 against 0.309, 0.331 (at 26d2395), then 0.347, 0.346 against
   0.287, 0.327 (ac06897); the ratio 1.51, 1.51 -> 1.38, 1.33, then 1.54, 1.55 -> 1.42, 1.29
   (runs 1.18-1.73); controller 0.13-0.14 -> 0.10-0.11, sensors 0.16-0.18 -> 0.14-0.16, loop
   0.07-0.08 -> 0.06-0.07. Where the rest goes (in the trial; perf counters, py-spy): a Python
   call costs ~1-2 us there against ~0.1 us warm (the controller 372-390 us a tick in the trial
   against 160 us replaying the same observations back to back; 250-318 against 94-101 after);
   the physics' first step of a tick ~100 us dearer than its later ones; each compiled stage's
   call costs as much before its loops run as they do: a no-op njit with stage a's 25
   arguments takes 37-45 us in the trial (8 us warm; numba's type dispatch ~14 us of it, the
   arguments' unboxing the rest), with b's 17 ~9 us, with c's 31 ~19 us (fast_pipeline.py
   passed them; the sixth pass below packs them); the slip detectors (control/slip*.py)
   a third of the controller's time in the lift and hold; the step loop's row copy ~8 us a
   step (memory-bound: three ways of copying measured alike).
   Issue 14's sixth pass (the compiled pipeline's buffers, state and constants in one
   workspace: 7, 7 and 11 arguments a stage instead of 25, 17 and 31; a
   batch in one compiled call with numpy's own exp and log inner loops called inside it,
   since reverted, below; the FSR hysteresis update in Python floats; FingerSlip's one-frame
   path), 1cb2eb7 alternated with 522d18d in separate processes (the range also holds the
   recorder's 2bd167d-3ddd8b5, off this no-log path), 4 rounds of 2, load 2.1-3.6: the
   overhead over its own physics 0.338, 0.355, 0.345, 0.353, 0.339, 0.341, 0.343, 0.334
   (median 0.342) against 0.313, 0.319, 0.299, 0.307, 0.306, 0.295, 0.296, 0.314 (0.306);
   sensors 0.154 -> 0.117 of its physics, controller 0.111 -> 0.110, loop 0.066 -> 0.068; the
   ratio 1.56 (runs 1.37-1.74) -> 1.45 (1.32-1.57), the trial's physics 1.17 -> 1.12 of bare.
   Step by step (each alternated with the commit before, 3 rounds of 2): the workspace 0.314 ->
   0.290, the one call 0.316 -> 0.308, the hysteresis and FingerSlip 0.322 -> 0.307. Where the
   rest goes (perf counters in the trial, bottle, load 2-4): the controller's step ~200-320 us
   a tick, the one compiled call 86 us, emit.biotac_frames 50-83 us (41 us warm: five frames,
   ten array views), read_joints 42 us, the plan's cache lookup 17 us, the hysteresis update
   ~190-230 us every tenth tick (a loop over five floats 55 us of it). What a call costs there
   is the memory it touches, code and data, cold after ~2.3 ms of mj_step over a 1 MiB L2,
   rather than its arguments or its arithmetic: the first numba call after the physics costs
   ~20 us whatever it takes (a no-op with 7 arguments 23.5 us, a 1-argument one right after it
   4.5 us, a ctypes call to a compiled no-op after those 26 us), and fewer arguments bought
   less than fewer calls. This script itself (--only-physics --repeats 3), 522d18d and 67e6bfc
   alternated twice at load 1.8-2.2: overhead 0.262, 0.267 -> 0.234, 0.235; ratio 1.41, 1.42 ->
   1.45, 1.34; the trial's first mj_step of a tick 402-409 us against its later 285 and the
   bare replay's 264-269 (522d18d's runs). Still over the 1.2x target: the trial's physics
   alone ran 1.0-1.2x its bare replay in these runs. The one compiled call was then taken out
   again (reverting dfcc8e6): it reached numpy's exp and log inner loops by reading the ufunc
   objects' C struct (PyUFuncObject) through ctypes, guarded by header checks and a bit-for-bit
   comparison, for 0.316 -> 0.308 of overhead, inside the runs' spread; a layout that a numpy
   release may change is too much to lean on for that. The figures above with "1cb2eb7" and
   "67e6bfc" include it; the three stages with numpy's calls between them are back, hashes the
   same (bottle:0 f30cdc2ce8550fef, tomato:475836 2fe518b8119b6dfe, numba and numpy kernels).
   Twenty-first session: the step loop as one call of MuJoCo's rollout (``mujoco._rollout``: a
   tick's steps and their sensor rows in C, every user input in its spec and no control array,
   the warm start passed; bit-identical to the loop over 400 ticks and in
   tests/sim/test_sim_speed_equivalence.py) saved 17 us a tick warm, but in the trial, 4 pairs
   alternated in one process (load ~1.2), its physics took 1.616 s against the loop's 1.526
   (CPU, medians) and the whole trial 2.038 against 1.928: not kept.
1. The full simulated bottle trial with the MCAP recorder on against the same trial (same seed)
   with no recorder, alternated so both see the same machine load; prints the ratio of medians
   (target <= 1.05x). Process CPU on/off at b4bc3ff 1.122x. After issue 14's second pass (/tf
   kinematics in whole columns, FSR readings as rows), alternated with its files at b4bc3ff
   (on 9e68d20): pairs 1.043, 0.904, 1.042, 1.074 against 1.123, 1.242, 1.154, 1.261 (earlier
   runs of this benchmark: 1.069x against 1.133x, 1.128x against 1.224x). The pairs spread
   +-0.1 at load ~5: ``bench_recorder.py --only-sim-trial`` measures the recorder's own CPU
   more steadily (docs/log-format.md). Third pass (BioTac frames with their rows), alternated
   with the code before it at load 1.3-2.2: pairs 0.915, 0.980, 1.104, 1.103, 0.690, 1.073,
   1.152, 1.033, 0.974 (median 1.033) against 0.810, 1.143, 1.011, 1.212, 1.132, 0.988, 1.210,
   1.097, 1.069 (median 1.097); the trials' CPU swung 4.4-8.0 s, too much to call 1.05x.
2. A realtime-paced trial: per-tick wall-clock lateness against the 100 Hz schedule
   (target p99 <= 1 ms).

Run: .venv/bin/python benchmarks/bench_trial.py [--repeats 3] [--realtime-s 5]
     [--only-physics: part 0 | --only-recorder: part 1]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np

from graspctl.control.grasp import ControlOutput, GraspController, Observation
from graspctl.frames import FsrForces, FsrFrame
from graspctl.profiles import load_object, load_rig
from graspctl.rig.sim import SimRig, kernels
from graspctl.session import TrialSetup, open_trial

Controls = list[tuple[int, np.ndarray, np.ndarray]]

CPU_S: list[float] = []


def one(setup: TrialSetup) -> float:
    """Wall time of the trial loop; its process CPU time (steadier on a shared VM) to CPU_S."""
    c0 = time.process_time()
    with open_trial(setup) as trial:
        res = trial.run()
    CPU_S.append(time.process_time() - c0)
    assert res.outcome.value == "success", res.summary()
    return res.wall_s


def trial_cpu(setup: TrialSetup) -> tuple[float, float, float, float, float, int, Controls]:
    """One trial, no log: (CPU s of the run, of its rig steps, of its sensor pipeline, of the
    controller's steps, of the FSR conversions, steps, the controls at every wait)."""
    pt = time.process_time
    split = [0.0, 0.0, 0.0, 0.0]
    step = GraspController.step

    def timed_step(self: GraspController, obs: Observation) -> ControlOutput:
        t0 = pt()
        out = step(self, obs)
        split[2] += pt() - t0
        return out

    with open_trial(setup) as trial:
        rig = trial.rig
        assert isinstance(rig, SimRig)
        eng = rig._eng()
        m, d, a = eng.m, eng.d, eng.arm_z_act
        process, advance_to = eng.process, eng.advance_to
        convert = trial.calibration.convert
        log: Controls = []

        def timed_convert(frame: FsrFrame) -> FsrForces:
            t0 = pt()
            out = convert(frame)
            split[3] += pt() - t0
            return out

        def timed_process() -> None:
            t0 = pt()
            process()
            split[1] += pt() - t0

        def recording_wait(t_ns: int) -> None:
            log.append((t_ns, d.ctrl.copy(), m.actuator_actrange[a].copy()))
            t0 = pt()
            advance_to(t_ns)
            split[0] += pt() - t0

        eng.process = timed_process  # type: ignore[method-assign]
        rig.clock.wait_until = recording_wait  # type: ignore[method-assign]
        trial.calibration.convert = timed_convert  # type: ignore[method-assign]
        GraspController.step = timed_step  # type: ignore[method-assign]
        try:
            c0 = pt()
            res = trial.run()
            cpu = pt() - c0
        finally:
            GraspController.step = step  # type: ignore[method-assign]
        steps = eng.steps
    assert res.outcome.value == "success", res.summary()
    return cpu, split[0] - split[1], split[1], split[2], split[3], steps, log


def bare_cpu(setup: TrialSetup, log: Controls) -> tuple[float, int]:
    """CPU s of bare ``mj_step`` over the same steps with the trial's controls."""
    pt = time.process_time
    with SimRig(load_rig(setup.rig_name), load_object(setup.object_name), setup.seed) as rig:
        m, d = rig.physics
        eng = rig._eng()
        a, dt_ns = eng.arm_z_act, eng.dt_ns
        step = mujoco.mj_step
        steps = 0
        spent = 0.0
        for t_ns, ctrl, actrange in log:
            d.ctrl[:] = ctrl
            m.actuator_actrange[a] = actrange
            n = -(-(t_ns - steps * dt_ns) // dt_ns)
            if n <= 0:
                continue
            t0 = pt()
            for _ in range(n):
                step(m, d)
            spent += pt() - t0
            steps += n
    return spent, steps


def bare_physics(setup: TrialSetup, repeats: int) -> None:
    """Part 0: the whole trial against bare mj_step, alternated, CPU time."""
    ratios, parts = [], []
    for _ in range(repeats):
        cpu, phys, sens, ctrl, fsr, steps, log = trial_cpu(setup)
        bare, bsteps = bare_cpu(setup, log)
        assert bsteps == steps, (bsteps, steps)
        ratios.append(cpu / bare)
        rest = cpu - phys - sens - ctrl - fsr
        parts.append((phys / bare, sens / bare, ctrl / bare, fsr / bare, rest / bare, cpu, bare))
    med = statistics.median
    ticks = len(log)
    k = kernels.load()
    path = "compiled (numba)" if k is not None else f"numpy ({kernels.unavailable_reason()})"
    print(f"whole trial, no log ({ticks} ticks, {steps} steps) against bare mj_step, CPU time:")
    print(f"  sensor pipeline: {path}")
    print(f"  trial {med(p[5] for p in parts):.3f} s, bare {med(p[6] for p in parts):.3f} s")
    print(
        f"  split / bare: physics {med(p[0] for p in parts):.2f}, sensors "
        f"{med(p[1] for p in parts):.2f}, controller {med(p[2] for p in parts):.2f}, FSR "
        f"conversion {med(p[3] for p in parts):.2f}, loop+rig I/O {med(p[4] for p in parts):.2f}"
    )
    print(
        f"  ratio trial / bare: {med(ratios):.2f}x (median of {repeats}: "
        f"{', '.join(f'{r:.2f}' for r in ratios)}; target <= 1.2x)"
    )
    # the same overhead over the trial's own physics: both from one run, so one load window
    over = [(p[5] - p[0] * p[6]) / (p[0] * p[6]) for p in parts]
    print(
        f"  (trial - its physics) / its physics: {med(over):.3f} (runs "
        f"{', '.join(f'{o:.3f}' for o in over)}; steadier than the ratio to the bare replay)"
    )


def step_times(setup: TrialSetup) -> None:
    """Part 0b: why the trial's physics costs more than the bare replay's, step by step.

    Each ``mj_step`` timed alone (thread CPU time), in the trial's own step loop and in the
    bare replay of its controls: the first step of a control tick against the tick's later
    ones, and the later ones against the bare replay's. The first step runs after the
    controller and the sensors have pushed the physics' data out of the caches."""
    tt = time.thread_time_ns
    step = mujoco.mj_step
    trial_steps: list[list[int]] = []
    with open_trial(setup) as trial:
        rig = trial.rig
        assert isinstance(rig, SimRig)
        eng = rig._eng()
        m, d, a = eng.m, eng.d, eng.arm_z_act
        log: Controls = []

        def timed_wait(t_ns: int) -> None:  # the rig's advance_to, each step timed
            log.append((t_ns, d.ctrl.copy(), m.actuator_actrange[a].copy()))
            n = -(-(t_ns - eng.now_ns()) // eng.dt_ns)
            row = []
            while n > 0:
                k = min(n, eng.buf.shape[0] - eng.nbuf)
                for i in range(eng.nbuf, eng.nbuf + k):
                    t0 = tt()
                    step(m, d)
                    row.append(tt() - t0)
                    eng.buf[i] = eng.sensordata
                eng.steps += k
                eng.nbuf += k
                n -= k
                if eng.nbuf == eng.buf.shape[0]:
                    eng.process()
            eng.process()
            if row:
                trial_steps.append(row)

        rig.clock.wait_until = timed_wait  # type: ignore[method-assign]
        trial.run()
    bare_steps: list[list[int]] = []
    with SimRig(load_rig(setup.rig_name), load_object(setup.object_name), setup.seed) as rig:
        m, d = rig.physics
        eng = rig._eng()
        a, dt_ns = eng.arm_z_act, eng.dt_ns
        steps = 0
        for t_ns, ctrl, actrange in log:
            d.ctrl[:] = ctrl
            m.actuator_actrange[a] = actrange
            n = -(-(t_ns - steps * dt_ns) // dt_ns)
            row = []
            for _ in range(max(n, 0)):
                t0 = tt()
                step(m, d)
                row.append(tt() - t0)
            if row:
                bare_steps.append(row)
            steps += max(n, 0)

    def firsts_rest(rows: list[list[int]]) -> tuple[float, float]:
        first = [r[0] for r in rows if len(r) > 1]
        rest = [x for r in rows if len(r) > 1 for x in r[1:]]
        return statistics.median(first) / 1e3, statistics.median(rest) / 1e3

    tf, tr = firsts_rest(trial_steps)
    bf, br = firsts_rest(bare_steps)
    print(
        f"  each mj_step timed alone, median us: trial first of a tick {tf:.0f}, later {tr:.0f}; "
        f"bare first {bf:.0f}, later {br:.0f}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--realtime-s", type=float, default=5.0)
    ap.add_argument("--object", default="bottle")
    ap.add_argument("--only-physics", action="store_true", help="part 0 only")
    ap.add_argument("--only-recorder", action="store_true", help="part 1 only")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        cal = d / "calibration"
        base = TrialSetup(object_name=args.object, seed=0, calibration_dir=cal)
        one(base)  # warm-up: imports, calibration cache, model compile
        if not args.only_recorder:
            bare_physics(base, args.repeats)
            step_times(base)
        if args.only_physics:
            return
        off: list[float] = []
        on: list[float] = []
        cpu_off: list[float] = []
        cpu_on: list[float] = []
        for i in range(args.repeats):
            off.append(one(base))
            cpu_off.append(CPU_S[-1])
            on.append(one(TrialSetup(object_name=args.object, seed=0, calibration_dir=cal,
                                     log_path=d / f"t{i}.mcap")))  # fmt: skip
            cpu_on.append(CPU_S[-1])
        m_off, m_on = statistics.median(off), statistics.median(on)
        size = (d / "t0.mcap").stat().st_size
        cpu = statistics.median(cpu_on) / statistics.median(cpu_off)
        print(
            f"trial wall time, recorder off: {m_off:.3f} s (runs {', '.join(f'{x:.3f}' for x in off)})"
        )
        print(
            f"trial wall time, recorder on : {m_on:.3f} s (runs {', '.join(f'{x:.3f}' for x in on)})"
        )
        pairs = statistics.median(b / a for a, b in zip(off, on, strict=True))
        print(
            f"ratio on/off: {m_on / m_off:.3f}x of medians, {pairs:.3f}x median of pairs "
            f"(target <= 1.05x); log {size / 1e6:.2f} MB"
        )
        print(f"process CPU time on/off (trial incl. setup): {cpu:.3f}x")
        if args.only_recorder:
            return

        rt = TrialSetup(object_name=args.object, seed=0, calibration_dir=cal, realtime=True,
                        log_path=d / "rt.mcap", max_duration_s=args.realtime_s)  # fmt: skip
        with open_trial(rt) as trial:
            res = trial.run()
        lat = res.tick_lateness_ms if res.tick_lateness_ms is not None else np.zeros(0)
        print(
            f"realtime pacing, {lat.size} ticks at 100 Hz with logging: lateness "
            f"p50 {np.percentile(lat, 50):.3f} ms, p99 {np.percentile(lat, 99):.3f} ms, "
            f"max {lat.max():.3f} ms   (target p99 <= 1 ms)"
        )


if __name__ == "__main__":
    main()
