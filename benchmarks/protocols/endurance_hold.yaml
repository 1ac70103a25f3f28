# The endurance benchmark's run: one configuration, both motors held at 0.5 A against the clamped
# foot for HOLD (the benchmark substitutes 10 min, or 30 s with --quick) at the rig's control
# rate, then a scale sample and the ramp down. Every command, reply and frame is recorded.
protocol: endurance_hold
description: A long hold on both motors, to watch memory, the recorder queue and the log.
configurations:
  - name: baseline
    preset: baseline
steps:
  - set_geometry: {}
  - pose:
      stance_start: {stride: 80 mm, kappa_max: 6, resolution: 2 mm}
      speed: 0.3 m/s
  - clamp: {}
  - ramp_current: {to: 0.5 A, duration: 1 s}
  - hold: {duration: HOLD}
  - sample_scale: {samples: 3, wait_stable: true, timeout: 5 s}
  - ramp_current: {to: 0 A, duration: 0.5 s}
  - release: {}
expectations:
  default: {abs: 3 N, rel: 15 %}
