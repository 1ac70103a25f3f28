protocol: broken
configurations:
  - name: baseline
steps:
  - hold: {duration: 1 s
