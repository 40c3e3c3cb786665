trees:
  main:
    read_blob: { data: abc }
