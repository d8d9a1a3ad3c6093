"""``graspctl sim serve --ros``: the simulated rig in real time behind the real rig's wires."""
