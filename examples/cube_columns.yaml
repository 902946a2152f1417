# Three columns of 5 cm cubes, three high, side by side 5 mm apart.
name: cube-columns
block: {size: [0.05, 0.05, 0.05], mass: 0.06}
slots:
  - {id: a1, position: [-0.055, 0.0, 0.025], yaw_deg: 0}
  - {id: a2, position: [-0.055, 0.0, 0.075], yaw_deg: 0}
  - {id: a3, position: [-0.055, 0.0, 0.125], yaw_deg: 0}
  - {id: b1, position: [0.0, 0.0, 0.025], yaw_deg: 0}
  - {id: b2, position: [0.0, 0.0, 0.075], yaw_deg: 0}
  - {id: b3, position: [0.0, 0.0, 0.125], yaw_deg: 0}
  - {id: c1, position: [0.055, 0.0, 0.025], yaw_deg: 0}
  - {id: c2, position: [0.055, 0.0, 0.075], yaw_deg: 0}
  - {id: c3, position: [0.055, 0.0, 0.125], yaw_deg: 0}
