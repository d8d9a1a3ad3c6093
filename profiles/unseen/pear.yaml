# Unseen object (issue 11): never used to tune the controller or the placement.
schema_version: 1
name: pear
label: Pear (irregular, soft)
shape: {kind: ellipsoid, size_m: [0.065, 0.065, 0.10]}
mass_kg: 0.17
friction: 0.55
material: soft
compliance: {stiffness_n_per_m: 5000.0}
randomise: {mass_kg: [0.13, 0.21], friction: [0.40, 0.70], offset_m: 0.02, yaw_deg: [-180, 180]}
notes: "Soft fruit, taller than wide."
