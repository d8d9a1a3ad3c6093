# Tuning object (placement rules of rig/sim/approach.py): never part of a success figure.
schema_version: 1
name: dev_cube55
label: 55 mm cube
shape: {kind: box, size_m: [0.055, 0.055, 0.055]}
mass_kg: 0.1
friction: 0.5
material: hard
compliance: {stiffness_n_per_m: null}
randomise: {mass_kg: [0.06, 0.14], friction: [0.4, 0.65], offset_m: 0.02, yaw_deg: [-180, 180]}
notes: "Made up to set the approach's size classes, so the unseen set stays out of tuning."
