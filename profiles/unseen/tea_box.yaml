# Unseen object (issue 11): never used to tune the controller or the placement.
schema_version: 1
name: tea_box
label: Tea box (small box)
shape: {kind: box, size_m: [0.07, 0.05, 0.12]}
mass_kg: 0.1
friction: 0.55
material: hard
compliance: {stiffness_n_per_m: null}
randomise: {mass_kg: [0.08, 0.14], friction: [0.40, 0.70], offset_m: 0.02, yaw_deg: [-180, 180]}
notes: "Cardboard box standing on its end."
