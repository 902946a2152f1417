# A staircase of 5 cm cubes: one, two and three cubes high, each stack against the last.
# Vision must tell a cube's top face from its sides and its height from the depth image.
name: cube-stairs
block: {size: [0.05, 0.05, 0.05], mass: 0.06}
slots:
  - {id: s1, position: [-0.065, 0.0, 0.025], yaw_deg: 0}
  - {id: s2, position: [0.0, 0.0, 0.025], yaw_deg: 0}
  - {id: s2-top, position: [0.0, 0.0, 0.075], yaw_deg: 0}
  - {id: s3, position: [0.065, 0.0, 0.025], yaw_deg: 0}
  - {id: s3-mid, position: [0.065, 0.0, 0.075], yaw_deg: 0}
  - {id: s3-top, position: [0.065, 0.0, 0.125], yaw_deg: 0}
