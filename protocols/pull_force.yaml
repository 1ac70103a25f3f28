# yaml-language-server: $schema=../schemas/protocol.schema.json
# The paper's static pull test: for each configuration, pose the foot at the start of that
# configuration's best 80 mm stance, clamp it to the rail, ramp both motors to 1 A in the
# direction that tensions the crane scale, hold, sample the scale, ramp down, release; 5 repeats.
protocol: pull_force
description: Static horizontal pull force at the stance start, baseline vs rescue geometries.
configurations:
  - name: baseline
    preset: baseline
  - name: retracted-BC
    preset: retracted-BC
  - name: elongated-N
    preset: elongated-N
steps:
  - set_geometry: {}
  - pose:
      stance_start: {stride: 80 mm, kappa_max: 6}
      speed: 0.15 m/s
  - repeat:
      times: 5
      steps:
        - clamp: {}
        - ramp_current: {to: 1 A, duration: 0.8 s}
        - hold: {duration: 0.3 s}
        - sample_scale: {samples: 3, wait_stable: true, timeout: 3 s}
        - ramp_current: {to: 0 A, duration: 0.2 s}
        - release: {}
expectations:
  default: {abs: 2 N, rel: 10 %}
  marginal_band: 20 %
published:
  baseline: {force: 58 N, uncertainty: 1 N, source: "Harris et al., pull test at 1 A bus current"}
  retracted-BC: {force: 91 N, uncertainty: 1 N, source: "Harris et al."}
  elongated-N: {force: 106 N, uncertainty: 2 N, source: "Harris et al."}
