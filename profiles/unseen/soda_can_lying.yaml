# Unseen object (issue 11): never used to tune the controller or the placement.
schema_version: 1
name: soda_can_lying
label: Full drinks can on its side (heavy, slippery, rolls)
shape: {kind: cylinder, radius_m: 0.033, height_m: 0.115, orientation: lying}
mass_kg: 0.37
friction: 0.38
material: hard
compliance: {stiffness_n_per_m: null}
randomise: {mass_kg: [0.35, 0.39], friction: [0.30, 0.45], offset_m: 0.02, yaw_deg: [-180, 180]}
notes: "Full 330 ml aluminium can (66 mm across, 115 mm long) lying down: full, so its mass is centred."
