"""Real recordings into graspctl logs: a ROS 1 or ROS 2 bag of Shadow's ``/rh/tactile`` or a CSV of
BioTac channels becomes an MCAP log that ``graspctl analyze`` reads like a recorded trial.

Rooms: :mod:`~graspctl.importers.model` (what an import produces, how absent channels are
marked, the writer), :mod:`~graspctl.importers.bags` (what ROS 1 and ROS 2 bags share),
:mod:`~graspctl.importers.rosbag1` and :mod:`~graspctl.importers.rosbag2` (bags, through
``rosbags``, the ``import`` extra) and :mod:`~graspctl.importers.csv_biotac` (CSV files, stdlib only).

No value is invented: a channel the source does not carry is marked absent per finger and per
channel in the log's metadata (``biotac_channels``) and written as the absent marker (see
:data:`~graspctl.importers.model.ABSENT_VALUE`), never as a constant that would read as data.
"""
