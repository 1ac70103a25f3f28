protocol: negative
configurations:
  - name: baseline
steps:
  - set_geometry: {}
  - wait: {duration: -2 s}
