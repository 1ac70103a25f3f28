protocol: units
configurations:
  - name: baseline
steps:
  - set_geometry: {}
  - wait: {duration: 3 fortnights}
