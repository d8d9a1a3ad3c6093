"""graspctl: tactile-only zero-shot grasping."""

__version__ = "0.1.0"
