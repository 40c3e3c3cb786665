trees:
  first:
    ok: {}
  second:
    ok: {}
