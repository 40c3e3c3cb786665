main_tree: mian
trees:
  main:
    ok: {}
