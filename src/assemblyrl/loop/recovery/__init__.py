"""The loop's recoveries, one module each: what the robot does when something goes wrong.

Each reads the world model, decides the tasks it wants done (a pure function of what is
believed, tested on its own), has the agent do them, and changes the world model by what came
of them:

- `release`: the fingers stopped short as they opened: grip again and open higher;
- `set_aside`: pick a block up and set it down where nothing lies;
- `push_over`: push a block lying on a side over onto a broad face;
- `slide`: slide a block the fingers cannot come down to, clear of the build;
- `clutter`: grip what no block's face explains at its top and let it fall flat;
- `uncover`: set aside what rests on the build, hiding a placed block;
- `straighten`: all of the above for what one search saw lying awkwardly;
- `slot_taken`: a held block whose slot is found taken is put aside, and the slot looked at;
- `dismantle`: searches short of blocks lost from the build pick each where it was placed.
"""
