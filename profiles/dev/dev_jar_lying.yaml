# Tuning object (placement rules of rig/sim/approach.py): never part of a success figure.
schema_version: 1
name: dev_jar_lying
label: Jar lying on its side, 70 mm across, 140 mm long
shape: {kind: cylinder, radius_m: 0.035, height_m: 0.14, orientation: lying}
mass_kg: 0.25
friction: 0.45
material: hard
compliance: {stiffness_n_per_m: null}
randomise: {mass_kg: [0.2, 0.3], friction: [0.35, 0.55], offset_m: 0.02, yaw_deg: [-180, 180]}
notes: "Made up to set the approach's size classes, so the unseen set stays out of tuning."
