include: [lib/cycle-a.yaml]
trees:
  main:
    ok: {}
