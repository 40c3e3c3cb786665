include: [lib/more.yaml]
trees:
  main:
    subtree: common_leaf
  common_leaf:
    ok: {}
