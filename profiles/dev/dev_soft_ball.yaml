# Tuning object (issue 11): large and soft, never part of a success figure.
schema_version: 1
name: dev_soft_ball
label: Soft ball, 130 mm
shape: {kind: sphere, radius_m: 0.065}
mass_kg: 0.15
friction: 0.85
material: soft
compliance: {stiffness_n_per_m: 500.0}
randomise: {mass_kg: [0.10, 0.22], friction: [0.7, 1.0], offset_m: 0.02, yaw_deg: [-180, 180]}
notes: "Made up as a stand-in for large stuffed balls, so the unseen set stays out of tuning."
