# Unseen object (issue 11): never used to tune the controller or the placement.
schema_version: 1
name: espresso_cup
label: Espresso cup (small, handle)
shape: {kind: mug, radius_m: 0.029, height_m: 0.062, handle_width_m: 0.02, handle_height_m: 0.04, handle_radius_m: 0.004}
mass_kg: 0.09
friction: 0.45
material: hard
compliance: {stiffness_n_per_m: null}
randomise: {mass_kg: [0.075, 0.11], friction: [0.35, 0.55], offset_m: 0.02, yaw_deg: [-180, 180]}
notes: "Thick-walled porcelain espresso cup, 58 mm across, 62 mm tall: small and low, with a small handle."
