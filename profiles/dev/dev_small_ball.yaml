# Tuning object (placement rules of rig/sim/approach.py): never part of a success figure.
schema_version: 1
name: dev_small_ball
label: Small ball, 60 mm
shape: {kind: sphere, radius_m: 0.030}
mass_kg: 0.06
friction: 0.55
material: hard
compliance: {stiffness_n_per_m: null}
randomise: {mass_kg: [0.04, 0.09], friction: [0.45, 0.65], offset_m: 0.02, yaw_deg: [-180, 180]}
notes: "Made up to set the approach's size classes, so the unseen set stays out of tuning."
