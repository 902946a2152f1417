# Invalid: 'top' overhangs 'base' by 50 mm, so its centre of mass is past the edge.
name: unstable
slots:
  - {id: base, position: [0.0, 0.0, 0.0075], yaw_deg: 0}
  - {id: top, position: [0.05, 0.0, 0.0225], yaw_deg: 0}
