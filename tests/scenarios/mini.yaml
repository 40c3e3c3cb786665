# A small mission over the scenario tests' instrumented leaves:
# `check` (condition on an environment flag), `act` (Running for `ticks`
# ticks, then Success), `decide` (writes `real:<policy>` to `out`).
trees:
  main:
    reactive_sequence:
      - check: { flag: gate }
      - sequence:
          - act: { label: explore, ticks: 5 }
          - act: { label: approach }
          - decide: { policy: "{policy}", out: "{next_action}" }
          - act: { label: pickup, ticks: 1 }
  twice:
    repeat:
      count: 2
      child:
        act: { label: loop }
  looping:
    on_finish: restart
    root:
      sequence:
        - act: { label: first, ticks: 1 }
        - boom: {}
