schema_version: 1
name: wine_glass
label: Transparent wine glass
shape: {kind: stemmed_glass, radius_m: 0.040, height_m: 0.10, stem_radius_m: 0.004, stem_height_m: 0.08, base_radius_m: 0.035}
mass_kg: 0.17
friction: 0.45
material: hard
compliance: {stiffness_n_per_m: null}
randomise: {mass_kg: [0.14, 0.22], friction: [0.3, 0.6], offset_m: 0.015, yaw_deg: [-180, 180]}
notes: Bowl grasped above the stem; smooth glass, low friction.
