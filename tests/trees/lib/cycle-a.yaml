include: [../invalid-include-cycle.yaml]
trees:
  from_a:
    ok: {}
