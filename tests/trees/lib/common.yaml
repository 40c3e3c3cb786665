# A library file: trees other files include.
include: [more.yaml]
trees:
  common_approach:
    sequence:
      - detect: { threshold: 0.4 }
      - subtree: common_leaf
  common_speak:
    say: { text: common, message: "{words}" }
