# Unseen object (issue 11): never used to tune the controller or the placement.
schema_version: 1
name: mustard
label: Mustard bottle (irregular)
shape: {kind: ellipsoid, size_m: [0.075, 0.055, 0.18]}
mass_kg: 0.3
friction: 0.5
material: hard
compliance: {stiffness_n_per_m: null}
randomise: {mass_kg: [0.22, 0.40], friction: [0.40, 0.65], offset_m: 0.02, yaw_deg: [-180, 180]}
notes: "Squat ellipsoidal plastic bottle."
