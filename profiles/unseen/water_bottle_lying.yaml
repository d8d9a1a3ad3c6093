# Unseen object (issue 11): never used to tune the controller or the placement.
schema_version: 1
name: water_bottle_lying
label: Half-full water bottle on its side (off-centre mass)
shape: {kind: cylinder, radius_m: 0.032, height_m: 0.21, orientation: lying, com_offset_m: [0.013, 0.0, -0.02]}
mass_kg: 0.27
friction: 0.5
material: hard
compliance: {stiffness_n_per_m: null}
randomise: {mass_kg: [0.22, 0.32], friction: [0.40, 0.65], offset_m: 0.02, yaw_deg: [-180, 180]}
notes: "500 ml PET bottle half full, lying down: the water lies in the lower half (its centre 0.42 r below the axis: the shape's +x is down when lying) and away from the empty neck; treated as rigid."
