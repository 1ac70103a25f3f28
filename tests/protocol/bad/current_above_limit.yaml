protocol: too_much_current
configurations:
  - name: baseline
steps:
  - set_geometry: {}
  - pose: {foot: [0.05 m, -0.2 m]}
  - clamp: {}
  - ramp_current: {to: 9 A, duration: 1 s}
