# Invalid: 'b' is only 50 mm from 'a' along x, so the two 75 mm blocks intersect.
name: overlap
slots:
  - {id: a, position: [0.0, 0.0, 0.0075], yaw_deg: 0}
  - {id: b, position: [0.05, 0.0, 0.0075], yaw_deg: 0}
