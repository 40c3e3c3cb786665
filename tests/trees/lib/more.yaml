trees:
  common_leaf:
    ok: {}
