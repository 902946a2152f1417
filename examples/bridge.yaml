# Two pillars of two 4 cm cubes, a 15 cm plank across them, two Jenga blocks on the plank.
name: bridge
slots:
  - {id: left1, position: [-0.055, 0.0, 0.02], yaw_deg: 0, block: {size: [0.04, 0.04, 0.04], mass: 0.08}}
  - {id: left2, position: [-0.055, 0.0, 0.06], yaw_deg: 0, block: {size: [0.04, 0.04, 0.04], mass: 0.08}}
  - {id: right1, position: [0.055, 0.0, 0.02], yaw_deg: 0, block: {size: [0.04, 0.04, 0.04], mass: 0.08}}
  - {id: right2, position: [0.055, 0.0, 0.06], yaw_deg: 0, block: {size: [0.04, 0.04, 0.04], mass: 0.08}}
  - {id: plank, position: [0.0, 0.0, 0.0875], yaw_deg: 0, block: {size: [0.15, 0.03, 0.015], mass: 0.1}}
  - {id: top-a, position: [-0.045, 0.0, 0.1025], yaw_deg: 90, block: {size: [0.075, 0.025, 0.015], mass: 0.05}}
  - {id: top-b, position: [0.045, 0.0, 0.1025], yaw_deg: 90, block: {size: [0.075, 0.025, 0.015], mass: 0.05}}
