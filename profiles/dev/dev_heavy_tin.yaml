# Tuning object (heavy and slippery standing class, one of issue 11's classes): never part of a
# success figure.
schema_version: 1
name: dev_heavy_tin
label: Heavy tin 90 mm across, 105 mm tall
shape: {kind: cylinder, radius_m: 0.045, height_m: 0.105}
mass_kg: 0.55
friction: 0.4
material: hard
compliance: {stiffness_n_per_m: null}
randomise: {mass_kg: [0.45, 0.65], friction: [0.32, 0.48], offset_m: 0.02, yaw_deg: [-180, 180]}
notes: "Made up for the heavy, slippery class, so the unseen set stays out of tuning."
