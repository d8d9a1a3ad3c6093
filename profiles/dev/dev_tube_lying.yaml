# Tuning object (placement rules of rig/sim/approach.py): never part of a success figure.
schema_version: 1
name: dev_tube_lying
label: Tube lying on its side, 52 mm across, 170 mm long
shape: {kind: cylinder, radius_m: 0.026, height_m: 0.17, orientation: lying}
mass_kg: 0.15
friction: 0.5
material: hard
compliance: {stiffness_n_per_m: null}
randomise: {mass_kg: [0.1, 0.2], friction: [0.4, 0.6], offset_m: 0.02, yaw_deg: [-180, 180]}
notes: "Made up to set the approach's size classes, so the unseen set stays out of tuning."
