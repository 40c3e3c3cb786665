trees:
  main:
    subtree: { tree: counter, ports: { n: 5 } }
  counter:
    count: { n: "{n}" }
