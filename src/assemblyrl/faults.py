"""The faults `assemblyrl run --inject` can put into a simulated episode, and their symptoms.

Only names and words here (the CLI lists them without loading the simulator); the injection
itself is `assemblyrl.sim.faults`.
"""

FAULT_KINDS = {
    "drop": "a carried block slips out of the fingers on the way to its slot",
    "slip": "the grasped block shifts 12-25 mm along the fingers",
    "nudge": "a block just placed is pushed 10-30 mm or turned 10-30 degrees",
    "miss": "one block is left out of a camera frame",
    "noise": "a camera frame gets sensor noise and another light",
    "remove": "a person takes a loose or placed block away",
    "add": "a person drops an extra block into the pick area or onto the build",
    "displace": "a person moves a placed block (a covered one too) 10-40 mm or turns it 10-45°",
    "occlude": "a hand covers part of the camera's view for one frame",
}
#: what the robot notices of each kind (`metrics.Recovery.trigger`), about the fault's own slot
#: (`episode.explains`): what follows later or elsewhere (a block the falling one knocked, a
#: block found lying on its side) is the robot seeing the world, not noticing the fault
SYMPTOMS = {
    "drop": ("dropped", "missing", "slot taken"),
    "slip": ("misplaced", "missing", "dropped"),
    "nudge": ("misplaced", "missing", "knocked", "unlike", "slot taken"),
    "miss": ("too few blocks",),
    "noise": ("noisy image", "too few blocks"),
    "remove": ("missing", "knocked", "covered", "unlike", "too few blocks", "cannot finish"),
    "add": ("covered", "stacked", "clutter", "in slot", "unlike", "slot taken"),
    "displace": ("misplaced", "missing", "knocked", "covered", "unlike", "slot taken"),
    "occlude": ("occluded",),
}
#: how an episode ends whose structure needs blocks that are not in the cell
CANNOT_FINISH = "the structure cannot be finished"
