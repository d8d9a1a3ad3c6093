# Unseen object (issue 11): never used to tune the controller or the placement.
schema_version: 1
name: marker_pen
label: Marker pen (long and thin)
shape: {kind: cylinder, radius_m: 0.009, height_m: 0.14}
mass_kg: 0.02
friction: 0.5
material: hard
compliance: {stiffness_n_per_m: null}
randomise: {mass_kg: [0.015, 0.03], friction: [0.35, 0.65], offset_m: 0.02, yaw_deg: [-180, 180]}
notes: "Long and thin: standing, 18 mm across."
