schema_version: 1
name: bottle
label: Bottle (500 ml plastic, part full)
shape: {kind: cylinder, radius_m: 0.033, height_m: 0.20}
mass_kg: 0.40
friction: 0.6
material: hard
compliance: {stiffness_n_per_m: null}
randomise: {mass_kg: [0.30, 0.55], friction: [0.45, 0.8], offset_m: 0.02, yaw_deg: [-180, 180]}
notes: PET bottle, 66 mm diameter.
