# Unseen object (issue 11): never used to tune the controller or the placement.
schema_version: 1
name: plush_ball
label: Plush ball (large, soft)
shape: {kind: sphere, radius_m: 0.06}
mass_kg: 0.12
friction: 0.8
material: soft
compliance: {stiffness_n_per_m: 600.0}
randomise: {mass_kg: [0.08, 0.16], friction: [0.65, 0.95], offset_m: 0.02, yaw_deg: [-180, 180]}
notes: "12 cm stuffed ball; squashes by several mm."
