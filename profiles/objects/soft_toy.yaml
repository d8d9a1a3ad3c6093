schema_version: 1
name: soft_toy
label: Soft toy
shape: {kind: ellipsoid, size_m: [0.09, 0.08, 0.14]}
mass_kg: 0.08
friction: 1.0
material: soft
compliance: {stiffness_n_per_m: 800.0, damping_ratio: 1.0}
randomise: {mass_kg: [0.05, 0.12], friction: [0.8, 1.2], offset_m: 0.02, yaw_deg: [-180, 180]}
notes: Plush toy, very compliant; modelled as a soft ellipsoid.
