# A gate: two parallel blocks on the table and a third across them.
# Lengths in metres in the build frame (z = 0 is the table), positions are block centres.
name: gate
block: {size: [0.075, 0.025, 0.015], mass: 0.05}   # the default block for every slot
slots:
  - {id: left, position: [0.0, -0.03, 0.0075], yaw_deg: 0}
  - {id: right, position: [0.0, 0.03, 0.0075], yaw_deg: 0}
  - {id: top, position: [0.0, 0.0, 0.0225], yaw_deg: 90}
after: [[right, left]]   # place right after left
