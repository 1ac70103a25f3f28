# Bus-injection tests: pose near the rest pose, clamp, ramp both motors to 1 A, hold (another
# node injects its frames here), ramp down, release. Short on purpose: one run per case.
protocol: hold_pull
configurations:
  - name: baseline
    preset: baseline
steps:
  - set_geometry: {}
  - pose:
      foot: [-2 cm, -20 cm]
      speed: 0.3 m/s
  - clamp: {}
  - ramp_current: {to: 1 A, duration: 0.1 s}
  - hold: {duration: 0.3 s}
  - ramp_current: {to: 0 A, duration: 0.05 s}
  - release: {}
