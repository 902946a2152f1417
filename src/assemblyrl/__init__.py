"""assemblyrl: generalized robotic assembly with vision, IK pick-and-place and RL sequencing."""

__version__ = "0.1.0"
