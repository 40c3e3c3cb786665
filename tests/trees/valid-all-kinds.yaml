# Every control and decorator kind once, with leaves of the test registry.
trees:
  main:
    reactive_sequence:
      - ok: {}
      - fallback:
          - inverter:
              detect: { threshold: 0.5 }
          - force_failure: { child: { ok: {} } }
          - force_success:
              name: always
              child:
                say: { text: hello }
      - parallel:
          success_threshold: 1
          failure_threshold: 2
          children:
            - move_to: { goal: 1.5, speed: 0.5, mode: slow, reached: "{at_goal}" }
            - wait: { seconds: 0.25 }
      - reactive_fallback:
          name: guard
          children:
            - timeout:
                seconds: 2
                child:
                  retry:
                    attempts: 3
                    child:
                      move_to: { goal: "{distance}" }
            - repeat:
                count: 2
                child:
                  sequence:
                    - count: { n: "{n}", total: "{n}" }
            - repeat:
                child: { ok: {} }
      - if_then_else:
          - detect: { threshold: 0.9, target: "{seen}" }
          - say: { text: seen, message: "{seen}" }
          - say: { text: nothing, message: "literal message" }
      - if_then_else: [ok: {}, ok: {}]
      - subtree: helper
  helper:
    sequence:
      - ok:
      - wait: { seconds: 0 }
