schema_version: 1
name: apple
label: Apple
shape: {kind: sphere, radius_m: 0.038}
mass_kg: 0.18
friction: 0.6
material: hard
compliance: {stiffness_n_per_m: null}
randomise: {mass_kg: [0.15, 0.22], friction: [0.45, 0.75], offset_m: 0.02, yaw_deg: [-180, 180]}
notes: Modelled as a sphere; waxy skin.
