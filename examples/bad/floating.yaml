# Invalid: 'top' hangs 15 mm above the top of 'base' with nothing under it.
name: floating
slots:
  - {id: base, position: [0.0, 0.0, 0.0075], yaw_deg: 0}
  - {id: top, position: [0.0, 0.0, 0.0375], yaw_deg: 0}
