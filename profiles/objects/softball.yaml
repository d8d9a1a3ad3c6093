schema_version: 1
name: softball
label: Softball
shape: {kind: sphere, radius_m: 0.0485}
mass_kg: 0.18
friction: 0.8
material: soft
compliance: {stiffness_n_per_m: 8000.0, damping_ratio: 1.0}
randomise: {mass_kg: [0.17, 0.20], friction: [0.6, 1.0], offset_m: 0.02, yaw_deg: [-180, 180]}
notes: 97 mm regulation softball, leather cover, slightly compliant.
