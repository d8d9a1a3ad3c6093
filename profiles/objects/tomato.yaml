schema_version: 1
name: tomato
label: Tomato
shape: {kind: sphere, radius_m: 0.033}
mass_kg: 0.12
friction: 0.7
material: soft
compliance: {stiffness_n_per_m: 4000.0, damping_ratio: 1.0}
randomise: {mass_kg: [0.09, 0.15], friction: [0.55, 0.85], offset_m: 0.02, yaw_deg: [-180, 180]}
notes: Ripe tomato; soft, squeezes under a firm grip.
