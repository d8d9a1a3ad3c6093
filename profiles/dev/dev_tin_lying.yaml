# Tuning object (placement rules of rig/sim/approach.py): never part of a success figure.
schema_version: 1
name: dev_tin_lying
label: Tin lying on its side, 74 mm across, 100 mm long
shape: {kind: cylinder, radius_m: 0.037, height_m: 0.10, orientation: lying}
mass_kg: 0.3
friction: 0.4
material: hard
compliance: {stiffness_n_per_m: null}
randomise: {mass_kg: [0.25, 0.35], friction: [0.32, 0.5], offset_m: 0.02, yaw_deg: [-180, 180]}
notes: "Made up to set the approach's size classes, so the unseen set stays out of tuning."
