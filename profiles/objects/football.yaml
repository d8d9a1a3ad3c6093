schema_version: 1
name: football
label: Football (mini foam)
shape: {kind: ellipsoid, size_m: [0.17, 0.10, 0.10]}
mass_kg: 0.10
friction: 0.8
material: soft
compliance: {stiffness_n_per_m: 3000.0, damping_ratio: 1.0}
randomise: {mass_kg: [0.07, 0.15], friction: [0.6, 1.0], offset_m: 0.02, yaw_deg: [-180, 180]}
notes: Mini foam American football lying on its side (a prolate spheroid balanced on its tip is an unstable equilibrium and toppled in the simulator).
