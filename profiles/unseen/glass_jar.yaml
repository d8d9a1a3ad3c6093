# Unseen object (issue 11): never used to tune the controller or the placement.
schema_version: 1
name: glass_jar
label: Glass jar (heavy, slippery)
shape: {kind: cylinder, radius_m: 0.040, height_m: 0.12}
mass_kg: 0.5
friction: 0.33
material: hard
compliance: {stiffness_n_per_m: null}
randomise: {mass_kg: [0.42, 0.60], friction: [0.28, 0.40], offset_m: 0.02, yaw_deg: [-180, 180]}
notes: "Filled jam jar: heavy and smooth."
