tres:
  main:
    ok: {}
