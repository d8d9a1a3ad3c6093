# Unseen object (issue 11): never used to tune the controller or the placement.
schema_version: 1
name: sponge
label: Sponge (flat, soft box)
shape: {kind: box, size_m: [0.09, 0.06, 0.04]}
mass_kg: 0.03
friction: 0.9
material: soft
compliance: {stiffness_n_per_m: 800.0}
randomise: {mass_kg: [0.02, 0.05], friction: [0.75, 1.05], offset_m: 0.02, yaw_deg: [-180, 180]}
notes: "Kitchen sponge lying flat: low and soft."
