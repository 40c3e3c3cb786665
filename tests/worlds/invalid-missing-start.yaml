# A required section is missing.
name: case
arena: { min: [-2.0, -2.0], max: [2.0, 2.0] }
pickup: { min: [-2.0, 1.25], max: [2.0, 2.0] }
