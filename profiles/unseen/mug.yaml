# Unseen object (issue 11): never used to tune the controller or the placement.
schema_version: 1
name: mug
label: Ceramic mug with handle (irregular)
shape: {kind: mug, radius_m: 0.041, height_m: 0.095, handle_width_m: 0.032, handle_height_m: 0.07, handle_radius_m: 0.006}
mass_kg: 0.33
friction: 0.45
material: hard
compliance: {stiffness_n_per_m: null}
randomise: {mass_kg: [0.28, 0.40], friction: [0.35, 0.55], offset_m: 0.02, yaw_deg: [-180, 180]}
notes: "Empty 300 ml stoneware mug, 82 mm across, 95 mm tall, glazed; the handle a 12 mm bar standing 32 mm out."
