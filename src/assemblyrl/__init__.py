"""assemblyrl: generalized robotic assembly with vision, IK pick-and-place and RL sequencing."""

from assemblyrl import envs  # noqa: F401  (registers the Gymnasium environments)

__version__ = "0.1.0"
