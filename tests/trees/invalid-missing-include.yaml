include:
  - lib/common.yaml
  - lib/no-such-file.yaml
trees:
  main:
    ok: {}
