protocol: typo
configurations:
  - name: baseline
steps:
  - set_geometry: {}
  - hold: {durration: 1 s}
