"""The PyBullet assembly cell (PyBullet's import banner is kept off stdout)."""

from assemblyrl.sim.quiet import c_output_silenced

with c_output_silenced():
    import pybullet  # noqa: F401
