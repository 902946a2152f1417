# Invalid: the y coordinate of 'a' is not a number.
name: non_number
slots:
  - {id: a, position: [0.0, abc, 0.0075], yaw_deg: 0}
