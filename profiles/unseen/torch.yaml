# Unseen object (issue 11): never used to tune the controller or the placement.
schema_version: 1
name: torch
label: Torch lying down (long and thin, heavy head)
shape: {kind: capsule, radius_m: 0.015, length_m: 0.16, orientation: lying, com_offset_m: [0.0, 0.0, 0.015]}
mass_kg: 0.16
friction: 0.4
material: hard
compliance: {stiffness_n_per_m: null}
randomise: {mass_kg: [0.12, 0.20], friction: [0.30, 0.50], offset_m: 0.02, yaw_deg: [-180, 180]}
notes: "Anodised aluminium torch with two AA cells, 30 mm across, 160 mm long, on its side; the head end heavier (centre of mass 15 mm towards it)."
