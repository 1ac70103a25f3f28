protocol: typo
configurations:
  - name: baseline
steps:
  - set_geometry: {}
  - hodl: {duration: 1 s}
