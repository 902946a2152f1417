# Invalid: 'colour' is not a slot field.
name: unknown_key
slots:
  - {id: a, position: [0.0, 0.0, 0.0075], yaw_deg: 0, colour: red}
