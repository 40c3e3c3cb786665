# A tree of control kinds only: valid against any leaf registry.
trees:
  main:
    on_finish: restart
    root:
      sequence:
        - wait: { seconds: 0.1 }
        - subtree: pause
  pause:
    repeat: { count: 2, child: { wait: { seconds: 0.05 } } }
