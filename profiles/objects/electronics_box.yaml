schema_version: 1
name: electronics_box
label: Electronics box
shape: {kind: box, size_m: [0.06, 0.10, 0.12]}
mass_kg: 0.25
friction: 0.5
material: hard
compliance: {stiffness_n_per_m: null}
randomise: {mass_kg: [0.15, 0.35], friction: [0.35, 0.65], offset_m: 0.02, yaw_deg: [-20, 20]}
notes: Cardboard box holding a small device.
