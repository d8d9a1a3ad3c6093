# Tuning object (issue 11): large and soft, never part of a success figure.
schema_version: 1
name: dev_soft_block
label: Foam block, 110 x 90 x 80 mm
shape: {kind: box, size_m: [0.11, 0.09, 0.08]}
mass_kg: 0.05
friction: 0.9
material: soft
compliance: {stiffness_n_per_m: 700.0}
randomise: {mass_kg: [0.03, 0.08], friction: [0.75, 1.05], offset_m: 0.02, yaw_deg: [-180, 180]}
notes: "Made up as a stand-in for sponges and foam, so the unseen set stays out of tuning."
