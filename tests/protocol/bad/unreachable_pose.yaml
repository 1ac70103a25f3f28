protocol: too_far
configurations:
  - name: baseline
steps:
  - set_geometry: {}
  - pose: {foot: [0.05 m, -60 cm]}
