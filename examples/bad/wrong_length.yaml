# Invalid: the position of 'a' has two coordinates instead of three.
name: wrong_length
slots:
  - {id: a, position: [0.0, 0.0], yaw_deg: 0}
