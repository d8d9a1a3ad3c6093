# Unseen object (issue 11): never used to tune the controller or the placement.
schema_version: 1
name: soap_bar
label: Soap bar (small rounded box, slippery)
shape: {kind: rounded_box, size_m: [0.09, 0.058, 0.032], corner_radius_m: 0.014}
mass_kg: 0.125
friction: 0.32
material: hard
compliance: {stiffness_n_per_m: null}
randomise: {mass_kg: [0.10, 0.15], friction: [0.22, 0.42], offset_m: 0.02, yaw_deg: [-180, 180]}
notes: "A dry 125 g bar of soap lying flat, rounded edges: low, small and smooth."
