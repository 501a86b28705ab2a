# Unity-style VR log preset (snap-behav column mapping, data/schemas/mapping.schema.json).
# Unity is left-handed with y up: the ground plane is (x, z), x east, z north; the log writes
# Time.time in milliseconds and positions in centimetres (many lab loggers multiply by 100).
# Transform.eulerAngles.y (yaw) is in degrees, 0 along +z (north), clockwise seen from above.
# Copy this file and change the column names or units to match your logger.
study: unity-vr
format: auto
columns:
  t: time_ms
  subject: participant
  task: task
  trial: trial
  heading: rot_y
position:
  columns: {x: pos_x, y: pos_y, z: pos_z}
  ground: [x, z]
  up: y
  unit: cm
time:
  unit: ms
  zero: trial
heading:
  unit: deg
  zero: north
  direction: cw
transform:
  mirror: none
  rotation_deg: 0
  scale: 1.0
  offset: [0.0, 0.0]
