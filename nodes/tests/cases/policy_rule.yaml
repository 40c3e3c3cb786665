# The rule policy against hand-worked junction cases (tests/policy_rule.rs).
#
# Each expected answer was worked out by hand from the rules in
# src/policy/rule.rs (scores, tie-breaks, bearings); the notes show the sums.
#
# A case: the junctions (the first is where the robot decides), as
# `[name, x, y, yaw, [pairs]]` or `{name, polar: [distance, degrees], pairs}`
# (yaw 0), or `authors: <junction>` for a junction of the authors' map
# (tests/fixtures/original/); `order: [hamburger, iced_coffee, hot_coffee,
# medicine]`; `history`: event lines (`took J ACTION`); `authors_history:
# true` for the authors' text log; `pose: [x, y, yaw]` of the robot.
# `expect`: any of action, code, rule, reason_has, not_action, target,
# not_target, not_direction. Every decision is also validated, and its code
# must be its action's. The decisions in full are in policy_rule.out.json
# (rewritten with CANOPY_BLESS=1).

# ---------------------------------------------------------------- enter here

- name: enters_a_useful_store_at_this_junction
  map:
    - [junction_1, 0, 0, 0, [left --- hamburger_store, right --- pharmacy]]
  order: [2, 0, 0, 0]
  expect: {action: left---hamburger_store, code: "1|||2", rule: enter-here}

- name: equal_scores_prefer_the_store_here
  note: "Cafe here (score 2) and a cafe 1 m away (score 2): tie-break (a)."
  map:
    - [junction_1, 0, 0, 0, [right --- cafe]]
    - [junction_2, 1, 0, 0, [straight --- cafe]]
  order: [0, 1, 1, 0]
  expect: {action: right---cafe, code: "3|||4"}

- name: a_higher_score_elsewhere_beats_a_store_here
  note: "Convenience here: 0.5 × 3 = 1.5; hamburger store ahead: 1 × 3 = 3."
  map:
    - [junction_1, 0, 0, 0, [left --- convenience_store, straight --- pharmacy]]
    - [junction_2, 3, 0, 0, [left --- hamburger_store]]
  order: [3, 0, 0, 0]
  expect:
    action: straight---continue
    rule: head-to-store
    reason_has: ["(junction_2, left, hamburger_store)"]

- name: convenience_store_serves_everything_at_half_weight
  note: "Only medicine wanted; no pharmacy known: convenience (0.5) is useful."
  map:
    - [junction_1, 0, 0, 0, [left --- cafe, right --- convenience_store]]
  order: [0, 0, 0, 1]
  expect: {action: right---convenience_store}

- name: a_visited_instance_is_not_entered_again
  note: "junction_2 lies at bearing −90° → right."
  map:
    - [junction_1, 0, 0, 0, [left --- hamburger_store, right --- pharmacy]]
    - [junction_2, 0, -3, 0, [left --- hamburger_store]]
  order: [1, 0, 0, 0]
  history: [took junction_1 left---hamburger_store]
  expect: {action: right---continue, reason_has: [junction_2]}

# ------------------------------------------------------------- heading rule
# A four-way junction at the origin facing `yaw`, and one hamburger store.

- name: heading_ahead_is_straight
  note: "+9.5°"
  map:
    - &fourway [junction_1, 0, 0, 0, [left --- pharmacy, right --- pharmacy, straight --- pharmacy]]
    - [junction_2, 3, 0.5, 0, [left --- hamburger_store]]
  order: [1, 0, 0, 0]
  expect: {action: straight---continue}

- name: heading_plus_90_is_left
  map:
    - *fourway
    - [junction_2, 0, 3, 0, [left --- hamburger_store]]
  order: [1, 0, 0, 0]
  expect: {action: left---continue, rule: head-to-store, reason_has: ["+90°"]}

- name: heading_minus_90_is_right
  map:
    - *fourway
    - [junction_2, 0, -3, 0, [left --- hamburger_store]]
  order: [1, 0, 0, 0]
  expect: {action: right---continue}

- name: heading_29_degrees_left_is_straight
  map:
    - *fourway
    - {name: junction_2, polar: [3, 29], pairs: [left --- hamburger_store]}
  order: [1, 0, 0, 0]
  expect: {action: straight---continue}

- name: heading_31_degrees_left_is_left
  map:
    - *fourway
    - {name: junction_2, polar: [3, 31], pairs: [left --- hamburger_store]}
  order: [1, 0, 0, 0]
  expect: {action: left---continue}

- name: heading_31_degrees_right_is_right
  map:
    - *fourway
    - {name: junction_2, polar: [3, -31], pairs: [left --- hamburger_store]}
  order: [1, 0, 0, 0]
  expect: {action: right---continue}

- name: heading_29_degrees_right_is_straight
  map:
    - *fourway
    - {name: junction_2, polar: [3, -29], pairs: [left --- hamburger_store]}
  order: [1, 0, 0, 0]
  expect: {action: straight---continue}

- name: heading_behind_left_goes_by_the_sign
  note: "+178°"
  map:
    - *fourway
    - [junction_2, -3, 0.1, 0, [left --- hamburger_store]]
  order: [1, 0, 0, 0]
  expect: {action: left---continue}

- name: heading_behind_right_goes_by_the_sign
  note: "−178°"
  map:
    - *fourway
    - [junction_2, -3, -0.1, 0, [left --- hamburger_store]]
  order: [1, 0, 0, 0]
  expect: {action: right---continue}

- name: heading_is_relative_to_the_junction_heading
  note: "Facing +y: a target at −x is 90° to the left."
  map:
    - [junction_1, 0, 0, 1.5707963267948966, [left --- pharmacy, right --- pharmacy, straight --- pharmacy]]
    - [junction_2, -3, 0, 0, [left --- hamburger_store]]
  order: [1, 0, 0, 0]
  expect: {action: left---continue}

- name: heading_wraps_facing_west
  note: "Facing west (yaw 3.0): a target at bearing −3.0 rad (−171.9°) is 0.28 rad (16°) to the left: straight."
  map:
    - [junction_1, 0, 0, 3.0, [left --- pharmacy, right --- pharmacy, straight --- pharmacy]]
    - {name: junction_2, polar: [3, -171.88733853924697], pairs: [left --- hamburger_store]}
  order: [1, 0, 0, 0]
  expect: {action: straight---continue}

- name: heading_wraps_facing_minus_pi
  note: "Facing −π (same as π): a target at +y is 90° to the right."
  map:
    - [junction_1, 0, 0, -3.141592653589793, [left --- pharmacy, right --- pharmacy, straight --- pharmacy]]
    - [junction_2, 0, 3, 0, [left --- hamburger_store]]
  order: [1, 0, 0, 0]
  expect: {action: right---continue}

- name: the_robot_pose_overrides_the_junction_pose
  note: "The junction faces +x (target left), but the robot actually faces +y."
  map:
    - *fourway
    - [junction_2, 0, 3, 0, [left --- hamburger_store]]
  order: [1, 0, 0, 0]
  pose: [0, 0, 1.5707963267948966]
  expect: {action: straight---continue}

- name: a_co_located_record_uses_the_world_direction_of_its_branch
  note: "The same junction mapped facing π: its right branch points to +y (π − π/2), which is 90° left of a robot facing +x."
  map:
    - [junction_1, 0, 0, 0, [left --- pharmacy, right --- pharmacy]]
    - [junction_2, 0.1, 0, 3.141592653589793, [right --- hamburger_store]]
  order: [1, 0, 0, 0]
  expect: {action: left---continue}

- name: tie_break_nearest_junction
  note: "Two cafes of equal score: the nearer junction wins."
  map:
    - [junction_1, 0, 0, 0, [left --- pharmacy, right --- pharmacy]]
    - [junction_2, 0, -5, 0, [left --- cafe]]
    - [junction_3, 0, 2, 0, [left --- cafe]]
  order: [0, 1, 0, 0]
  expect: {action: left---continue, reason_has: ["(junction_3, left, cafe)"]}

- name: tie_break_direction_order
  note: "Two cafes at one junction: straight before left before right."
  map:
    - [junction_1, 0, 0, 0, [left --- pharmacy, straight --- pharmacy]]
    - [junction_2, 3, 0, 0, [left --- cafe, right --- cafe, straight --- cafe]]
  order: [0, 0, 1, 0]
  expect: {action: straight---continue, reason_has: ["(junction_2, straight, cafe)"]}

# -------------------------------------------------------------- exploration

- name: no_branch_toward_the_target_falls_back_to_an_untried_branch
  note: "The target is straight ahead but this junction has only left and right."
  map:
    - [junction_1, 0, 0, 0, [left --- pharmacy, right --- pharmacy]]
    - [junction_2, 3, 0, 0, [left --- hamburger_store]]
  order: [1, 0, 0, 0]
  expect: {action: left---continue, rule: explore-untried, reason_has: [no straight branch]}

- name: untried_branches_straight_first
  note: "Nothing useful is known."
  map:
    - &three_way [junction_1, 0, 0, 0, [left --- pharmacy, right --- cafe, straight --- pharmacy]]
  order: [2, 0, 0, 0]
  expect: {action: straight---continue, rule: explore-untried}

- name: untried_branches_then_left
  map: [*three_way]
  order: [2, 0, 0, 0]
  history: [took junction_1 straight---continue]
  expect: {action: left---continue}

- name: untried_branches_then_right
  map: [*three_way]
  order: [2, 0, 0, 0]
  history: [took junction_1 straight---continue, took junction_1 left---continue]
  expect: {action: right---continue}

- name: all_tried_the_least_recent
  note: "All tried: the least recently taken (left, then straight, then right → left)."
  map: [*three_way]
  order: [2, 0, 0, 0]
  history:
    - took junction_1 left---continue
    - took junction_1 straight---continue
    - took junction_1 right---continue
  expect: {action: left---continue, rule: explore-least-recent}

- name: branches_tried_at_other_junctions_do_not_count_here
  map: [*three_way]
  order: [2, 0, 0, 0]
  history: [took junction_9 straight---continue]
  expect: {action: straight---continue}

# ---------------------------------------------------------------- pickup

- name: pickup_directions_are_avoided_while_shopping
  map:
    - [junction_1, 0, 0, 0, [straight --- pickup, right --- pharmacy]]
  order: [1, 0, 0, 0]
  expect: {action: right---continue, reason_has: [pickup directions avoided]}

- name: pickup_directions_are_avoided_when_the_target_lies_down_them
  note: "Also when the bearing to the target points down the pickup branch."
  map:
    - [junction_1, 0, 0, 0, [straight --- pickup, left --- pharmacy]]
    - [junction_2, 3, 0, 0, [left --- hamburger_store]]
  order: [1, 0, 0, 0]
  expect: {action: left---continue, reason_has: [avoided while items remain]}

- name: only_pickup_here_while_shopping_passes_through_with_continue
  map:
    - [junction_1, 0, 0, 0, [left --- pickup]]
  order: [1, 0, 0, 0]
  expect: {action: left---continue, code: "1|||5", rule: pickup-only}

- name: pickup_once_the_order_is_complete
  map:
    - [junction_1, 0, 0, 0, [right --- pickup, left --- hamburger_store]]
  order: [0, 0, 0, 0]
  expect: {action: right---pickup, code: "3|||5", rule: pickup-here}

- name: complete_order_heads_for_the_nearest_pickup_junction
  map:
    - [junction_1, 0, 0, 0, [left --- cafe, right --- pharmacy]]
    - [junction_2, 0, 5, 0, [left --- pickup]]
    - [junction_3, 0, -2, 0, [straight --- pickup]]
  order: [0, 0, 0, 0]
  expect: {action: right---continue, rule: head-to-pickup, reason_has: [junction_3]}

- name: complete_order_without_a_known_pickup_explores_never_a_store
  map:
    - [junction_1, 0, 0, 0, [left --- cafe, straight --- pharmacy]]
  order: [0, 0, 0, 0]
  expect: {action: straight---continue, rule: explore-untried}

# ------------------------------------------------- the authors' own files

- name: authors_map_fresh_start_at_junction_1
  note: >-
    Scores for (3, 2, 3, 1): cafe 5, convenience 4.5, hamburger 3, pharmacy 1.
    Cafes at junction_4/7/9/13, none here; nearest to junction_1 is
    junction_7 (0.628 m; junction_13 is 0.633 m). Bearing 46.7°, heading
    88.9° → Δ −42° → right, which junction_1 has.
  authors: junction_1
  order: [3, 2, 3, 1]
  expect: {action: right---continue, reason_has: ["(junction_7, left, cafe)", "-42°"]}

- name: authors_map_enters_the_cafe_at_junction_4
  note: "Cafe straight at junction_4 ties with the other cafes at score 5: here wins."
  authors: junction_4
  order: [3, 2, 3, 1]
  expect: {action: straight---cafe, code: "2|||4"}

- name: authors_history_marks_the_cafe_at_junction_4_visited
  note: >-
    The log entered (junction_4, straight, cafe) and (junction_9, right, cafe).
    Left: junction_7 (3.63 m) and junction_13 (3.50 m) → junction_13,
    bearing 90.0°, heading −0.9° → Δ +91° → left.
  authors: junction_4
  authors_history: true
  order: [3, 2, 3, 1]
  expect: {action: left---continue, reason_has: ["(junction_13, right, cafe)"]}

- name: authors_history_at_junction_10
  note: "junction_10 faces west (−179.6°); nearest unvisited cafe junction_7 at bearing 90.0° → Δ −90.4° → right."
  authors: junction_10
  authors_history: true
  order: [3, 2, 3, 1]
  expect: {action: right---continue, reason_has: [junction_7]}

- name: authors_history_at_junction_8
  note: >-
    One hamburger left; junction_8's own hamburger store was entered, so
    head for junction_5 (3.52 m, bearing −90°, heading 0.3°) → right, past it.
  authors: junction_8
  authors_history: true
  order: [1, 0, 0, 0]
  expect: {action: right---continue, reason_has: ["(junction_5, left, hamburger_store)"]}

- name: authors_map_pickup_when_complete_at_junction_12
  authors: junction_12
  order: [0, 0, 0, 0]
  expect: {action: straight---pickup}

- name: authors_map_pickup_when_complete_at_junction_2
  authors: junction_2
  order: [0, 0, 0, 0]
  expect: {code: "3|||5"}

- name: authors_map_complete_heads_for_the_nearest_pickup
  note: "From junction_1 the nearest pickup junction is junction_8 (1.60 m vs 1.63 m for junction_2): bearing 15.7°, heading 88.9° → Δ −73° → right."
  authors: junction_1
  order: [0, 0, 0, 0]
  expect: {action: right---continue, reason_has: [junction_8]}

- name: authors_map_pickup_branch_avoided_while_shopping
  note: "While shopping, junction_12's pickup branch is avoided."
  authors: junction_12
  order: [0, 0, 0, 1]
  expect: {not_direction: straight}
