trees:
  main:
    say: { text: "{words}" }
