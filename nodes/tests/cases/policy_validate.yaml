# Validation of actions against a junction, and the `<d>|||<a>` code form
# (tests/policy_validate.rs). `pairs` default to the junction
# [left --- pharmacy, right --- pickup]; `order`: shopping (the original's
# example order) or done (complete). `expect`: ok, or the InvalidAction
# variant the action fails with.

validate:
  - {name: a store in its direction, action: left---pharmacy, order: shopping, expect: ok}
  - {name: continue while shopping, action: left---continue, order: shopping, expect: ok}
  - {name: continue down the pickup branch is discouraged not forbidden, action: right---continue, order: shopping, expect: ok}
  - {name: pickup once complete, action: right---pickup, order: done, expect: ok}
  - {name: continue once complete, action: left---continue, order: done, expect: ok}
  - {name: a store in the pickup direction is a mismatch too, action: right---pharmacy, order: shopping, expect: StoreMismatch}
  - {name: no pickup while shopping, action: right---pickup, order: shopping, expect: PickupWhileShopping}
  - {name: a junction without pairs has no valid action, pairs: [], action: straight---continue, order: shopping, expect: NoPairs}
  - {name: merged junctions may sign two POIs in one direction (cafe), pairs: [left --- cafe, left --- pharmacy], action: left---cafe, order: shopping, expect: ok}
  - {name: merged junctions may sign two POIs in one direction (pharmacy), pairs: [left --- cafe, left --- pharmacy], action: left---pharmacy, order: shopping, expect: ok}

# Codes that parse_code rejects as MalformedCode.
malformed_codes:
  - ""
  - "9|||9"
  - "0|||1"
  - "1|||0"
  - "1|||6"
  - "1||1"
  - "1|||"
  - "|||1"
  - "a|||b"
  - "12|||1"
  - "1|||12"
  - "1|||2|||3"
  - "left|||1"
  - "1 ||| 2 extra"
  - "-1|||2"
  - "１|||２"

# resolve_code at the default junction: the action, or the error variant.
# Code 5 means pickup only in a pickup direction with the order complete.
resolve:
  - {name: 5 toward pickup once complete, code: "3|||5", order: done, expect: right---pickup}
  - {name: 5 toward pickup while shopping continues, code: "3|||5", order: shopping, expect: right---continue}
  - {name: 5 elsewhere continues, code: "1|||5", order: done, expect: left---continue}
  - {name: a store code, code: "1|||3", order: shopping, expect: left---pharmacy}
  - {name: the wrong store, code: "1|||4", order: shopping, expect: StoreMismatch}
  - {name: a missing direction, code: "2|||5", order: shopping, expect: DirectionUnavailable}
