# Geometrically valid, but 'far' is 2 m from the build origin: out of any arm's reach.
name: unreachable
slots:
  - {id: near, position: [0.0, 0.0, 0.0075], yaw_deg: 0}
  - {id: far, position: [2.0, 0.0, 0.0075], yaw_deg: 0}
