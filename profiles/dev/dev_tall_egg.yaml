# Tuning object (tall irregular class, one of issue 11's classes): never part of a success
# figure.
schema_version: 1
name: dev_tall_egg
label: Tall egg-shaped bottle, 68 x 52 mm, 160 mm tall
shape: {kind: ellipsoid, size_m: [0.068, 0.052, 0.16]}
mass_kg: 0.25
friction: 0.5
material: hard
compliance: {stiffness_n_per_m: null}
randomise: {mass_kg: [0.2, 0.32], friction: [0.4, 0.6], offset_m: 0.02, yaw_deg: [-180, 180]}
notes: "Made up for the tall irregular class, so the unseen set stays out of tuning."
