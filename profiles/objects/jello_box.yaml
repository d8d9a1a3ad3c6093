schema_version: 1
name: jello_box
label: Jello box
shape: {kind: box, size_m: [0.035, 0.09, 0.075]}
mass_kg: 0.10
friction: 0.55
material: hard
compliance: {stiffness_n_per_m: null}
randomise: {mass_kg: [0.08, 0.12], friction: [0.4, 0.7], offset_m: 0.02, yaw_deg: [-20, 20]}
notes: Small cardboard box standing upright, broad face towards the palm.
