"""Simulated rig speed: a 15 s trial with every sensor against bare ``mj_step`` on the same model.

Run: ``.venv/bin/python benchmarks/bench_sim.py [--object bottle] [--seed 0] [--repeat 3]``

1. A scripted grasp-lift-hold (:mod:`graspctl.rig.sim.scripted`) of 15 s of simulated time on
   the full :class:`~graspctl.rig.sim.SimRig`: BioTac frames (PDC, electrodes, 2 kHz PAC), FSR
   frames at 500 Hz and truth at 100 Hz, all read every 10 ms control tick, as a trial does.
   Its controls (every actuator's target, every tick) are recorded.
2. The same model from the same seed, the recorded controls replayed tick by tick, physics only:
   ``mj_step`` the same number of times, no sensor processing. Same contacts, same load.

Prints both wall times and their ratio (target <= 1.15). Timings on a shared machine wobble: the
best of ``--repeat`` runs of each is reported.
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from graspctl.profiles import load_object, load_rig
from graspctl.rig.sim import SimRig
from graspctl.rig.sim.scripted import ScriptParams, run_scripted

TRIAL_S = 15.0


def _params() -> ScriptParams:
    # settle 0.3 + close (~2) + squeeze 0.3 + lift 4.2 + hold: padded to TRIAL_S below.
    return ScriptParams(hold_s=8.0)


def full_trial(obj: str, seed: int) -> tuple[float, int, list[tuple[int, np.ndarray, np.ndarray]]]:
    rig = SimRig(load_rig("sim"), load_object(obj), seed=seed)
    with rig:
        m, d = rig.physics
        a = rig._eng().arm_z_act
        log: list[tuple[int, np.ndarray, np.ndarray]] = []
        clock = rig.clock
        orig = clock.wait_until

        def recording_wait(t_ns: int) -> None:
            log.append((t_ns, d.ctrl.copy(), m.actuator_actrange[a].copy()))
            orig(t_ns)

        clock.wait_until = recording_wait  # type: ignore[method-assign]
        t0 = time.perf_counter()
        run_scripted(rig, _params(), keep_frames=False)
        while clock.now_ns() < TRIAL_S * 1e9:  # pad to exactly TRIAL_S, still reading
            clock.wait_until(clock.now_ns() + 10_000_000)
            rig.tactile.read_biotac()
            rig.fsr.read_fsr()
            rig.truth.read_truth()  # type: ignore[union-attr]
        wall = time.perf_counter() - t0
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
            t0 = time.perf_counter()
            for _ in range(n):
                mujoco.mj_step(m, d)
            spent += time.perf_counter() - t0
            steps += n
    return spent, steps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--object", default="bottle")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    fulls, bares = [], []
    for _ in range(args.repeat):
        wall, steps, log = full_trial(args.object, args.seed)
        bare, bsteps = bare_replay(args.object, args.seed, log)
        fulls.append(wall)
        bares.append(bare)
    wall, bare = min(fulls), min(bares)
    print(f"object {args.object}, seed {args.seed}, {TRIAL_S:.0f} s simulated, {steps} steps")
    print(
        f"full rig, all sensors read every 10 ms: {wall:.3f} s wall ({TRIAL_S / wall:.1f}x real time)"
    )
    print(f"bare mj_step, same steps ({bsteps}), same controls: {bare:.3f} s wall")
    print(f"ratio full / bare: {wall / bare:.2f} (target <= 1.15)")


if __name__ == "__main__":
    main()
