# Tuning object (placement rules of rig/sim/approach.py): never part of a success figure.
schema_version: 1
name: dev_rod_lying
label: Rod lying on its side, 26 mm across, 150 mm long
shape: {kind: capsule, radius_m: 0.013, length_m: 0.15, orientation: lying}
mass_kg: 0.12
friction: 0.45
material: hard
compliance: {stiffness_n_per_m: null}
randomise: {mass_kg: [0.08, 0.16], friction: [0.35, 0.55], offset_m: 0.02, yaw_deg: [-180, 180]}
notes: "Made up to set the approach's size classes, so the unseen set stays out of tuning."
