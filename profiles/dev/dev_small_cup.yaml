# Tuning object (placement rules of rig/sim/approach.py): never part of a success figure.
schema_version: 1
name: dev_small_cup
label: Small cup with a handle, 64 mm across, 58 mm tall
shape: {kind: mug, radius_m: 0.032, height_m: 0.058, handle_width_m: 0.022, handle_height_m: 0.038, handle_radius_m: 0.005}
mass_kg: 0.12
friction: 0.5
material: hard
compliance: {stiffness_n_per_m: null}
randomise: {mass_kg: [0.09, 0.15], friction: [0.4, 0.6], offset_m: 0.02, yaw_deg: [-180, 180]}
notes: "Made up to set the approach's size classes, so the unseen set stays out of tuning."
