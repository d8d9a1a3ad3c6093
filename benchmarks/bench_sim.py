"""Simulated rig speed: a 15 s trial with every sensor against bare ``mj_step`` on the same model.

Run: ``.venv/bin/python benchmarks/bench_sim.py [--object bottle] [--seed 0] [--repeat 3]``

1. A scripted grasp-lift-hold (:mod:`graspctl.rig.sim.scripted`) of 15 s of simulated time on
   the full :class:`~graspctl.rig.sim.SimRig`: BioTac frames (PDC, electrodes, 2 kHz PAC), FSR
   frames at 500 Hz and truth at 100 Hz, all read every 10 ms control tick, as a trial does.
   Its controls (every actuator's target, every tick) are recorded.
2. The same model from the same seed, the recorded controls replayed tick by tick, physics only:
   ``mj_step`` the same number of times, no sensor processing. Same contacts, same load.

Prints both process CPU times (``time.process_time``: steadier than wall time on a shared
machine) and their ratio (target <= 1.15), and the full trial's CPU time split:
physics (``mj_step`` and the per-step row copy inside ``wait_until``), sensors (the rig's batched
sensor pipeline, ``Engine.process``) and the Python loop (the scripted controller, reading the
frames, the recording). Timings on a shared machine still wobble: each figure is the median of
``--repeat`` runs, and the ratio is taken run by run (full and bare back to back) before the
median. The sensor pipeline is the compiled one where numba is installed
(``GRASPCTL_SIM_KERNEL=numpy`` for the numpy one; the same numbers either way).
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import dataclass

import mujoco
import numpy as np

from graspctl.profiles import load_object, load_rig
from graspctl.rig.sim import SimRig, kernels
from graspctl.rig.sim.scripted import ScriptParams, run_scripted

TRIAL_S = 15.0


def _params() -> ScriptParams:
    # settle 0.3 + close (~2) + squeeze 0.3 + lift 4.2 + hold: padded to TRIAL_S below.
    return ScriptParams(hold_s=8.0)


@dataclass
class Split:
    """Where the full trial's CPU time went (seconds)."""

    advance: float = 0.0  # all of wait_until: physics + sensors
    sensors: float = 0.0  # the sensor pipeline inside it


def full_trial(
    obj: str, seed: int, split: Split | None = None
) -> tuple[float, int, list[tuple[int, np.ndarray, np.ndarray]]]:
    rig = SimRig(load_rig("sim"), load_object(obj), seed=seed)
    with rig:
        m, d = rig.physics
        eng = rig._eng()
        a = eng.arm_z_act
        if split is not None:
            pc = time.process_time
            process, advance_to = eng.process, eng.advance_to

            def timed_process() -> None:
                t0 = pc()
                process()
                split.sensors += pc() - t0

            def timed_advance(t_ns: int) -> None:
                t0 = pc()
                advance_to(t_ns)
                split.advance += pc() - t0

            eng.process = timed_process  # type: ignore[method-assign]
            eng.advance_to = timed_advance  # type: ignore[method-assign]
        log: list[tuple[int, np.ndarray, np.ndarray]] = []
        clock = rig.clock
        orig = clock.wait_until

        def recording_wait(t_ns: int) -> None:
            log.append((t_ns, d.ctrl.copy(), m.actuator_actrange[a].copy()))
            orig(t_ns)

        clock.wait_until = recording_wait  # type: ignore[method-assign]
        t0 = time.process_time()
        run_scripted(rig, _params(), keep_frames=False)
        while clock.now_ns() < TRIAL_S * 1e9:  # pad to exactly TRIAL_S, still reading
            clock.wait_until(clock.now_ns() + 10_000_000)
            rig.tactile.read_biotac()
            rig.fsr.read_fsr()
            rig.truth.read_truth()  # type: ignore[union-attr]
        wall = time.process_time() - t0
        steps = rig._eng().steps
    return wall, steps, log


def bare_replay(
    obj: str, seed: int, log: list[tuple[int, np.ndarray, np.ndarray]]
) -> tuple[float, int]:
    rig = SimRig(load_rig("sim"), load_object(obj), seed=seed)
    with rig:
        m, d = rig.physics
        a = rig._eng().arm_z_act
        dt_ns = rig._eng().dt_ns
        steps = 0
        spent = 0.0
        for t_ns, ctrl, actrange in log:
            d.ctrl[:] = ctrl
            m.actuator_actrange[a] = actrange
            n = -(-(t_ns - steps * dt_ns) // dt_ns)
            if n <= 0:
                continue
            t0 = time.process_time()
            for _ in range(n):
                mujoco.mj_step(m, d)
            spent += time.process_time() - t0
            steps += n
    return spent, steps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--object", default="bottle")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    fulls, bares, ratios, splits = [], [], [], []
    for _ in range(args.repeat):
        sp = Split()
        wall, steps, log = full_trial(args.object, args.seed, sp)
        bare, bsteps = bare_replay(args.object, args.seed, log)
        fulls.append(wall)
        bares.append(bare)
        ratios.append(wall / bare)
        splits.append(sp)
    med = statistics.median
    wall, bare = med(fulls), med(bares)
    ticks = len(log)
    phys = med([s.advance - s.sensors for s in splits])
    sens = med([s.sensors for s in splits])
    loop = med([f - s.advance for f, s in zip(fulls, splits, strict=True)])
    print(f"object {args.object}, seed {args.seed}, {TRIAL_S:.0f} s simulated, {steps} steps")
    k = kernels.load()
    why = kernels.unavailable_reason()
    print(f"sensor pipeline: {'compiled (numba)' if k is not None else f'numpy ({why})'}")
    print(
        f"full rig, all sensors read every 10 ms: {wall:.3f} s CPU ({TRIAL_S / wall:.1f}x real time)"
    )
    print(f"bare mj_step, same steps ({bsteps}), same controls: {bare:.3f} s CPU")
    print(f"full trial split ({ticks} ticks; per tick; / bare):")
    for name, v in (("physics", phys), ("sensors", sens), ("python loop", loop)):
        print(f"  {name:12s} {v:.3f} s  {v / ticks * 1e6:6.0f} us  {v / bare:.2f}")
    print(
        f"ratio full / bare: {med(ratios):.2f} (median of {args.repeat}: "
        f"{', '.join(f'{r:.2f}' for r in ratios)}; target <= 1.15)"
    )


if __name__ == "__main__":
    main()
