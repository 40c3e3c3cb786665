# A confidence threshold above 1.
name: case
arena: { min: [-2.0, -2.0], max: [2.0, 2.0] }
blocks:
  - { name: B, min: [-0.5, -0.5], max: [0.5, 0.5] }
junctions:
  - { name: J, pos: [-1.25, -1.25], kind: L }
pickup: { min: [-2.0, 1.25], max: [2.0, 2.0] }
start: { pos: [-1.25, 0.0], heading: S }
perception:
  detector: onnx
  model: models/best.onnx
  conf: 1.5
