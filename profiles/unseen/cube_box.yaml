# Unseen object (issue 11): never used to tune the controller or the placement.
schema_version: 1
name: cube_box
label: Small cube box
shape: {kind: box, size_m: [0.05, 0.05, 0.05]}
mass_kg: 0.06
friction: 0.55
material: hard
compliance: {stiffness_n_per_m: null}
randomise: {mass_kg: [0.04, 0.09], friction: [0.40, 0.70], offset_m: 0.02, yaw_deg: [-180, 180]}
notes: "A 5 cm cardboard cube: small and low."
