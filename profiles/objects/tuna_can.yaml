schema_version: 1
name: tuna_can
label: Tuna can
shape: {kind: cylinder, radius_m: 0.0425, height_m: 0.035}
mass_kg: 0.17
friction: 0.5
material: hard
compliance: {stiffness_n_per_m: null}
randomise: {mass_kg: [0.15, 0.20], friction: [0.35, 0.65], offset_m: 0.02, yaw_deg: [-180, 180]}
notes: Standard 85 mm x 35 mm steel can; low and wide, hard for the fingertips to reach.
