protocol: unclamped
configurations:
  - name: baseline
steps:
  - set_geometry: {}
  - pose: {foot: [0.05 m, -0.2 m]}
  - ramp_current: {to: 1 A, duration: 1 s}
