"""Gymnasium environments, registered on `import assemblyrl` as `assemblyrl/<Name>-v0`."""

from gymnasium.envs.registration import register, registry

SEQUENCING_ID = "assemblyrl/Sequencing-v0"

if SEQUENCING_ID not in registry:
    # The env truncates itself (max_steps), so no TimeLimit wrapper is added.
    register(id=SEQUENCING_ID, entry_point="assemblyrl.envs.scene:make_sequencing_env")
