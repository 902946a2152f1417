# Invalid YAML: the second slot's flow mapping is never closed (YAML notices at line 6).
name: broken
slots:
  - {id: a, position: [0.0, 0.0, 0.0075], yaw_deg: 0}
  - {id: b, position: [0.1, 0.0, 0.0075], yaw_deg: 0
after: []
