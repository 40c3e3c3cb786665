trees:
  main:
    subtree: { tree: speak, ports: { mesage: "{m}" } }
  speak:
    say: { text: x, message: "{message}" }
