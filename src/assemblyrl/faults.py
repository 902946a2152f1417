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
}
#: what the robot may notice after each kind (`metrics.Recovery.trigger`)
SYMPTOMS = {
    "drop": (
        "dropped",
        "missing",
        "too few blocks",
        "fallen",
        "leaning",
        "stacked",
        "knocked",
        "covered",
        "clutter",
    ),
    "slip": ("misplaced", "missing", "dropped"),
    "nudge": ("misplaced", "missing", "knocked"),
    "miss": ("too few blocks", "missing"),
    "noise": ("noisy image", "too few blocks", "misplaced"),
}
