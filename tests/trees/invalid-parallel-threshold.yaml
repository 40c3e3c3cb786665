trees:
  main:
    parallel:
      success_threshold: 3
      children:
        - ok: {}
        - ok: {}
