# Unseen object (issue 11): never used to tune the controller or the placement.
schema_version: 1
name: deodorant_stick
label: Deodorant stick (tall rounded box)
shape: {kind: rounded_box, size_m: [0.066, 0.038, 0.13], corner_radius_m: 0.016}
mass_kg: 0.1
friction: 0.45
material: hard
compliance: {stiffness_n_per_m: null}
randomise: {mass_kg: [0.08, 0.13], friction: [0.35, 0.60], offset_m: 0.02, yaw_deg: [-180, 180]}
notes: "Oval-section plastic stick standing on its flat end, 66 x 38 mm, 130 mm tall."
