"""assemblyrl: generalized robotic assembly with vision, IK pick-and-place and RL sequencing.

The Python API: `assemblyrl.build(structure, ...)` assembles a structure in simulation as
`assemblyrl run` does, with its options and defaults (`assemblyrl.api`); importing the package
only registers the Gymnasium environments (`assemblyrl/Sequencing-v0`, ...), so it stays light:
`build` and the simulator load on first use.
"""

from assemblyrl import envs  # noqa: F401  (registers the Gymnasium environments)

__version__ = "0.1.0"
__all__ = ["__version__", "build"]

#: what is loaded on first use, and from where
_LAZY = {"build": "assemblyrl.api"}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'assemblyrl' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})
