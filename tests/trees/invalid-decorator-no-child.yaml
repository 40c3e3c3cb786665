trees:
  main:
    retry: { attempts: 0 }
