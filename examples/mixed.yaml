# Three block sizes: two Jenga blocks on the table, a plank across them, a cube on the plank.
# Vision must match each detection to a size the structure needs.
name: mixed
slots:
  - {id: left, position: [-0.05, 0.0, 0.0075], yaw_deg: 90, block: {size: [0.075, 0.025, 0.015], mass: 0.05}}
  - {id: right, position: [0.05, 0.0, 0.0075], yaw_deg: 90, block: {size: [0.075, 0.025, 0.015], mass: 0.05}}
  - {id: plank, position: [0.0, 0.0, 0.0225], yaw_deg: 0, block: {size: [0.15, 0.03, 0.015], mass: 0.1}}
  - {id: cube, position: [0.0, 0.0, 0.05], yaw_deg: 0, block: {size: [0.04, 0.04, 0.04], mass: 0.08}}
