# yaml-language-server: $schema=world.schema.json
# The paper's corridor mall (original-stack §5): the SIM world of the
# authors' Gazebo stack, rebuilt for canopy's 2-D simulator.
#
# Free space is the arena minus three solid blocks, which leaves 1.5 m wide
# corridors on x = -2, 0, 2 and y = -2.75, 0.75, 2.75 (x = 0 only between
# y -2.75 and 0.75). Signboards hang on a 0.24 m box at each signed junction,
# at z 0.37-0.44: the robot drives under them, so they are no obstacle.
#
# Start: (0, -2) facing north (+y). Driving north, the robot meets the
# T-junction (0, 0.75) and reads SB09 (read heading N): "left ---
# convenience_store, right --- pharmacy", which is exactly junction_1 of the
# authors' own semantic_map.json (pose 0.013, 0.306, yaw 1.551). Facing south
# it would start 0.63 m from SB08, already inside the tag approach range.
name: mall
description: The paper's corridor mall (original-stack §5).

arena: { min: [-2.75, -3.5], max: [2.75, 3.5] }

blocks:
  - { name: SW, min: [-1.25, -2.0], max: [-0.75, 0.0] }
  - { name: SE, min: [0.75, -2.0], max: [1.25, 0.0] }
  - { name: N, min: [-1.25, 1.5], max: [1.25, 2.0] }

junctions:
  - { name: J1, pos: [-2.0, -2.75], kind: L }
  - { name: J2, pos: [0.0, -2.75], kind: T }
  - { name: J3, pos: [2.0, -2.75], kind: L }
  - { name: J4, pos: [-2.0, 0.75], kind: T }
  - { name: J5, pos: [0.0, 0.75], kind: T }
  - { name: J6, pos: [2.0, 0.75], kind: T }

# SIM AprilTags are 0.021 m; each arrow's tag sits in its slot (left -0.0655,
# straight 0.0112, right 0.0879 m along the 0.23 m board) at z 0.325.
tag_size: 0.021

# read_heading: the robot's heading when it faces the board squarely
# (Gazebo yaw 0 -> N, pi -> S, pi/2 -> W, -pi/2 -> E).
signboards:
  - name: SB01
    pos: [-2.0, -2.629]
    read_heading: S
    junction: J1
    arrows:
      - { dir: left, poi: convenience_store, tag: 1 }
  - name: SB02
    pos: [-2.0, 0.629]
    read_heading: N
    junction: J4
    arrows:
      - { dir: straight, poi: pickup, tag: 2 }
      - { dir: right, poi: convenience_store, tag: 3 }
  - name: SB03
    pos: [-2.0, 0.871]
    read_heading: S
    junction: J4
    arrows:
      - { dir: left, poi: convenience_store, tag: 4 }
      - { dir: straight, poi: hamburger_store, tag: 5 }
  - name: SB04
    pos: [-1.879, -2.75]
    read_heading: W
    junction: J1
    arrows:
      - { dir: right, poi: hamburger_store, tag: 6 }
  - name: SB05
    pos: [-1.879, 0.75]
    read_heading: W
    junction: J4
    arrows:
      - { dir: left, poi: hamburger_store, tag: 7 }
      - { dir: right, poi: pickup, tag: 8 }
  - name: SB06
    pos: [-0.121, -2.75]
    read_heading: E
    junction: J2
    arrows:
      - { dir: left, poi: pharmacy, tag: 9 }
      - { dir: straight, poi: cafe, tag: 10 }
  - name: SB07
    pos: [-0.121, 0.75]
    read_heading: E
    junction: J5
    arrows:
      - { dir: straight, poi: pharmacy, tag: 11 }
      - { dir: right, poi: cafe, tag: 12 }
  - name: SB08
    pos: [0.0, -2.629]
    read_heading: S
    junction: J2
    arrows:
      - { dir: left, poi: cafe, tag: 13 }
      - { dir: right, poi: convenience_store, tag: 14 }
  - name: SB09
    pos: [0.0, 0.629]
    read_heading: N
    junction: J5
    arrows:
      - { dir: left, poi: convenience_store, tag: 15 }
      - { dir: right, poi: pharmacy, tag: 16 }
  - name: SB10
    pos: [0.121, -2.75]
    read_heading: W
    junction: J2
    arrows:
      - { dir: straight, poi: convenience_store, tag: 17 }
      - { dir: right, poi: pharmacy, tag: 18 }
  - name: SB11
    pos: [0.121, 0.75]
    read_heading: W
    junction: J5
    arrows:
      - { dir: left, poi: cafe, tag: 19 }
      - { dir: straight, poi: convenience_store, tag: 20 }
  - name: SB12
    pos: [1.879, -2.75]
    read_heading: E
    junction: J3
    arrows:
      - { dir: left, poi: hamburger_store, tag: 21 }
  - name: SB13
    pos: [1.879, 0.75]
    read_heading: E
    junction: J6
    arrows:
      - { dir: left, poi: pickup, tag: 22 }
      - { dir: right, poi: hamburger_store, tag: 23 }
  - name: SB14
    pos: [2.0, -2.629]
    read_heading: S
    junction: J3
    arrows:
      - { dir: right, poi: cafe, tag: 24 }
  - name: SB15
    pos: [2.0, 0.629]
    read_heading: N
    junction: J6
    arrows:
      - { dir: left, poi: pharmacy, tag: 25 }
      - { dir: straight, poi: pickup, tag: 26 }
  - name: SB16
    pos: [2.0, 0.871]
    read_heading: S
    junction: J6
    arrows:
      - { dir: straight, poi: hamburger_store, tag: 27 }
      - { dir: right, poi: pharmacy, tag: 28 }

# Store fronts are 0.4 x 0.3 m planes at z 0.2 on the block faces. Stock
# follows the store types (hamburger_store: hamburger; cafe: iced and hot
# coffee; pharmacy: medicine; convenience_store: some of everything) and
# covers the original's example order (3 hamburger, 2 iced_coffee,
# 3 hot_coffee, 1 medicine) several ways.
stores:
  - name: burger_red
    type: hamburger_store
    pos: [-1.251, -1.0]
    facing: W
    entrance: [-1.75, -1.0]
    shelf: { pos: [-1.30, -1.0], width: 0.4, spacing: 0.1 }
    inventory: { hamburger: 2 }
  - name: burger_yellow
    type: hamburger_store
    pos: [1.251, -1.0]
    facing: E
    entrance: [1.75, -1.0]
    shelf: { pos: [1.30, -1.0], width: 0.4, spacing: 0.1 }
    inventory: { hamburger: 2 }
  - name: cafe_blue
    type: cafe
    pos: [-0.749, -0.7]
    facing: E
    entrance: [-0.25, -0.7]
    shelf: { pos: [-0.70, -0.7], width: 0.4, spacing: 0.1 }
    inventory: { hot_coffee: 2, iced_coffee: 1 }
  - name: cafe_yellow
    type: cafe
    pos: [1.0, -2.01]
    facing: S
    entrance: [1.0, -2.5]
    shelf: { pos: [1.0, -2.05], width: 0.4, spacing: 0.1 }
    inventory: { hot_coffee: 2, iced_coffee: 1 }
  - name: phar_white
    type: pharmacy
    pos: [0.749, -1.3]
    facing: W
    entrance: [0.25, -1.3]
    shelf: { pos: [0.70, -1.15], width: 0.8, spacing: 0.1 }
    inventory: { medicine: 2 }
  - name: phar_red
    type: pharmacy
    pos: [1.0, 1.49]
    facing: S
    entrance: [1.0, 1.0]
    shelf: { pos: [0.80, 1.45], width: 0.8, spacing: 0.1 }
    inventory: { medicine: 2 }
  - name: store_green
    type: convenience_store
    pos: [-1.0, -2.01]
    facing: S
    entrance: [-1.0, -2.5]
    shelf: { pos: [-1.0, -2.05], width: 0.4, spacing: 0.1 }
    inventory: { hamburger: 1, iced_coffee: 1, hot_coffee: 1, medicine: 1 }
  - name: store_blue
    type: convenience_store
    pos: [-1.0, 1.49]
    facing: S
    entrance: [-1.0, 1.0]
    shelf: { pos: [-1.0, 1.45], width: 0.4, spacing: 0.1 }
    inventory: { hamburger: 1, iced_coffee: 1, hot_coffee: 1, medicine: 1 }

# The objects of final_map_object.world at their exact poses (burger ->
# hamburger, cup -> iced_coffee, mug -> hot_coffee, box -> medicine); the
# rest of each inventory is laid out along the shelf.
objects:
  - { class: hamburger, pos: [-1.302, -1.030], store: burger_red }
  - { class: hamburger, pos: [1.290, -1.019], store: burger_yellow }
  - { class: iced_coffee, pos: [-0.980, -2.042], store: store_green }
  - { class: iced_coffee, pos: [-0.997, 1.458], store: store_blue }
  - { class: hot_coffee, pos: [0.983, -2.045], store: cafe_yellow }
  - { class: hot_coffee, pos: [-0.727, -0.712], store: cafe_blue }
  - { class: medicine, pos: [0.720, -0.782], store: phar_white }
  - { class: medicine, pos: [0.493, 1.434], store: phar_red }

# The SafetyZone plane: 5.5 x 0.75 m at (0, 3.125), against the pickup wall.
pickup: { min: [-2.75, 2.75], max: [2.75, 3.5] }

start: { pos: [0.0, -2.0], heading: N }
