# Unseen object (issue 11): never used to tune the controller or the placement.
schema_version: 1
name: shampoo
label: Shampoo bottle (tall and thin)
shape: {kind: cylinder, radius_m: 0.022, height_m: 0.22}
mass_kg: 0.25
friction: 0.45
material: hard
compliance: {stiffness_n_per_m: null}
randomise: {mass_kg: [0.18, 0.32], friction: [0.35, 0.60], offset_m: 0.02, yaw_deg: [-180, 180]}
notes: "Tall, thin, part full."
