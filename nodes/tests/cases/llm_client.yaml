# The chat client's exchanges against a scripted server (tests/llm_client.rs):
# retries, timeouts, the deadline and transport faults. Each case: the
# replies in order (tags as in llm_decision.yaml), `settings` over the test
# defaults (connect/attempt timeout 0.5 s, 2 retries, backoff 0.01-0.05 s,
# Retry-After cap 0.1 s, deadline 3 s), `refused: true` for a port that
# refuses connections; then what the exchange must show. `content`: the
# reply used; `fault`: the fault kind instead; `http_status` (`none`: no
# response); `attempts`; `requests` the server saw; `raw_has`; timing:
# `within_deadline` (deadline + 2 s), `before_deadline`, `under_s`.

- name: server error is retried then succeeds
  replies: [!status 500, !status 503, !content "1|||2"]
  expect: {content: "1|||2", attempts: 3, requests: 3}

- name: persistent 500 gives http_status after bounded retries (1 + max_retries)
  replies: [!status 500]
  expect: {fault: http_status, http_status: 500, attempts: 3, requests: 3, raw_has: scripted error, within_deadline: true}

- name: client error 4xx is not retried
  replies: [!status 401]
  expect: {fault: http_status, http_status: 401, attempts: 1}

- name: rate limit honours Retry-After up to the cap
  note: "The server asks for 30 s; the cap (0.1 s) applies, so the retry comes long before the 3 s deadline."
  replies: [!rate_limited "30", !content "3|||3"]
  expect: {content: "3|||3", attempts: 2, before_deadline: true}

- name: rate limit longer than the deadline gives up at once
  settings: {retry_after_cap_s: 60.0, deadline_s: 1.0}
  replies: [!rate_limited "30", !content "3|||3"]
  expect: {fault: rate_limited, http_status: 429, attempts: 1, requests: 1}

- name: slow reply times out
  settings: {timeout_s: 0.2, max_retries: 1}
  replies: [!delayed {secs: 2, then: !content "2|||5"}]
  expect: {fault: timeout, attempts: 2, http_status: none, within_deadline: true}

- name: deadline bounds the whole exchange
  settings: {timeout_s: 10.0, deadline_s: 0.3}
  replies: [!delayed {secs: 5, then: !content "2|||5"}]
  expect: {fault: deadline, attempts: 1, under_s: 3}

- name: connection refused
  refused: true
  expect: {fault: connect, attempts: 3, http_status: none, within_deadline: true}

- name: close mid-response
  settings: {max_retries: 0}
  replies: [close_mid_response]
  expect: {fault: closed_mid_response, http_status: 200}

- name: close mid-response is retried
  replies: [close_mid_response, !content "1|||1"]
  expect: {content: "1|||1", attempts: 2}

- name: close without response is a transport fault
  settings: {max_retries: 0}
  replies: [close_without_response]
  expect: {fault: transport, http_status: none}
