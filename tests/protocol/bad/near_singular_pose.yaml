protocol: singular
configurations:
  - name: baseline
steps:
  - set_geometry: {}
  - pose: {foot: [-0.235 m, -0.1 m]}
