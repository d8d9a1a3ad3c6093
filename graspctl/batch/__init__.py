"""Batches of simulated trials at scale: objects x seeds x parameter settings.

- :mod:`graspctl.batch.plan`: the grid (``--set`` sweeps), each trial's identity and log name;
- :mod:`graspctl.batch.execute`: one trial in whichever process runs it;
- :mod:`graspctl.batch.local`: this process, or spawned worker processes;
- :mod:`graspctl.batch.ray_runner`: Ray tasks on a cluster (optional extra ``ray``);
- :mod:`graspctl.batch.results`: ``results.jsonl``, ``summary.json``/``summary.md``;
- :mod:`graspctl.batch.run`: the batch itself (resume, results as they arrive).

Nothing here imports MuJoCo or Ray at import time; workers import them when they run a trial.
"""
