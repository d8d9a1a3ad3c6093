# Unseen object (issue 11): never used to tune the controller or the placement.
schema_version: 1
name: orange
label: Orange
shape: {kind: sphere, radius_m: 0.038}
mass_kg: 0.18
friction: 0.6
material: soft
compliance: {stiffness_n_per_m: 4000.0}
randomise: {mass_kg: [0.14, 0.22], friction: [0.45, 0.75], offset_m: 0.02, yaw_deg: [-180, 180]}
notes: "Firm, slightly compliant peel."
