# Junction decisions by LLM against a scripted server (tests/llm_decision.rs):
# each case's replies, in order, then the expected outcome at junction_2 of
# the authors' map (left hamburger_store, right pickup) with 2 hamburgers and
# 1 medicine wanted. `fault`: the fault kind logged (none: no fault);
# `source`: llm (the model's reply used) or fallback (the rule policy's);
# `action`: the action taken. Every answer is also validated, must arrive
# within the deadline, and is logged once with the same fault.
#
# Replies (YAML tags): `!content TEXT`, `!status CODE`, `empty_choices`,
# `!rate_limited RETRY_AFTER` (every request), `!delayed {secs, then: REPLY}`,
# `close_mid_response`.

- name: valid reply
  replies: [!content "1|||2"]
  source: llm
  action: left---hamburger_store

- name: valid reply with surrounding whitespace
  replies: [!content "  1|||2\n"]
  source: llm
  action: left---hamburger_store

- name: valid, disagreeing
  replies: [!content "1|||5"]
  source: llm
  action: left---continue

- name: malformed text
  replies: [!content I would turn left into the hamburger store.]
  fault: malformed
  source: fallback
  action: left---hamburger_store

- name: code with trailing words
  replies: [!content "1|||2 because burgers"]
  fault: malformed
  source: fallback
  action: left---hamburger_store

- name: topic form instead of codes
  replies: [!content left---hamburger_store]
  fault: malformed
  source: fallback
  action: left---hamburger_store

- name: codes out of range
  replies: [!content "9|||9"]
  fault: invalid_code
  source: fallback
  action: left---hamburger_store

- name: impossible direction
  replies: [!content "2|||5"]
  fault: invalid_direction
  source: fallback
  action: left---hamburger_store

- name: store that does not match the POI
  replies: [!content "1|||3"]
  fault: store_mismatch
  source: fallback
  action: left---hamburger_store

- name: store code toward the pickup branch
  replies: [!content "3|||2"]
  fault: store_mismatch
  source: fallback
  action: left---hamburger_store

- name: pickup while shopping
  replies: [!content "3|||5"]
  fault: pickup_while_shopping
  source: fallback
  action: left---hamburger_store

- name: empty choices
  replies: [empty_choices]
  fault: empty_choices
  source: fallback
  action: left---hamburger_store

- name: "500"
  replies: [!status 500]
  fault: http_status
  source: fallback
  action: left---hamburger_store

- name: 500 then valid
  replies: [!status 502, !content "1|||2"]
  source: llm
  action: left---hamburger_store

- name: 429 with Retry-After, then valid
  replies: [!rate_limited "2", !content "1|||2"]
  source: llm
  action: left---hamburger_store

- name: 429 every time
  replies: [!rate_limited "1"]
  fault: rate_limited
  source: fallback
  action: left---hamburger_store

- name: reply slower than the timeout
  replies: [!delayed {secs: 3, then: !content "1|||2"}]
  fault: timeout
  source: fallback
  action: left---hamburger_store

- name: closes mid-response
  replies: [close_mid_response]
  fault: closed_mid_response
  source: fallback
  action: left---hamburger_store
