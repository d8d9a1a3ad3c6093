# Unseen object (issue 11): never used to tune the controller or the placement.
schema_version: 1
name: spray_can
label: Spray can (heavy, slippery)
shape: {kind: cylinder, radius_m: 0.033, height_m: 0.19}
mass_kg: 0.42
friction: 0.38
material: hard
compliance: {stiffness_n_per_m: null}
randomise: {mass_kg: [0.35, 0.50], friction: [0.30, 0.45], offset_m: 0.02, yaw_deg: [-180, 180]}
notes: "Painted steel; heavy and slippery."
