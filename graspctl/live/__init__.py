"""Live views of a running trial: :mod:`~graspctl.live.foxglove_sink` (Foxglove's WebSocket
protocol, `graspctl grasp --foxglove`), :mod:`~graspctl.live.messages` (the log's topics and
fields as JSON) and :mod:`~graspctl.live.hand_model` (the hand's URDF and per-tick /tf, from
the MuJoCo scene). Nothing here is imported unless ``--foxglove`` is given."""
