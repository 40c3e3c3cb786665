trees:
  main:
    on_finish: restrat
    root:
      ok: {}
