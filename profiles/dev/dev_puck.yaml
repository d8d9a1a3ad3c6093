# Tuning object (placement rules of rig/sim/approach.py): never part of a success figure.
schema_version: 1
name: dev_puck
label: Puck, 70 mm across, 25 mm tall
shape: {kind: cylinder, radius_m: 0.035, height_m: 0.025}
mass_kg: 0.12
friction: 0.5
material: hard
compliance: {stiffness_n_per_m: null}
randomise: {mass_kg: [0.08, 0.16], friction: [0.35, 0.6], offset_m: 0.02, yaw_deg: [-180, 180]}
notes: "Made up to set the approach's size classes, so the unseen set stays out of tuning."
