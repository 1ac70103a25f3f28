# yaml-language-server: $schema=../schemas/protocol.schema.json
# Calibration run for `benchrig calibrate`: data from which the bench's torque constant, joint
# friction and calibration offsets can be told apart (issue 14).
# - Three geometries (the paper's baseline and its two rescue configurations) and two poses each:
#   the same two foot targets in every geometry, chosen where all three are well conditioned
#   (condition number <= 2.5) and insensitive to a foot error (<= 1 % of the force per mm,
#   `benchrig validate --json` gives each pose's `sensitivity_per_mm`), and far apart so that each
#   motor's share of the pull, and the way an offset error moves it, differ between them.
# - At each pose the current steps up through three levels, 0.33 -> 0.67 -> 1 A, in the
#   direction that tensions the scale, and the scale is sampled at each level once it has
#   settled: the force's slope against the current is the torque constant, its offset the
#   friction. The steps only go up while the foot is loaded, so static friction opposes the
#   torque at every sample (on unloading it would reverse).
# - The hold before sampling is 4 time constants of the simulated scale's settling (0.3 s): a
#   display still settling reads low by a share of the last step, the same at every level, which
#   a fit takes for friction (at 0.8 s it moved the torque constant and friction by about one
#   standard uncertainty). Three levels leave time for that hold within 2 minutes; four at the
#   same hold would not.
# - 3 repeats, each re-clamping the foot. About 100 s of steps on the simulated rig.
protocol: calibrate
description: Current staircases at two well-conditioned poses in three geometries, for calibration.
configurations:
  - name: baseline
    preset: baseline
  - name: retracted-BC
    preset: retracted-BC
  - name: elongated-N
    preset: elongated-N
steps:
  - set_geometry: {}
  - pose: {foot: [-5 cm, -21 cm], speed: 0.3 m/s}
  - repeat:
      times: 3
      steps: &staircase
        - clamp: {}
        - ramp_current: {to: 0.33 A, duration: 0.05 s}
        - hold: {duration: 1.2 s}
        - sample_scale: {samples: 3, wait_stable: true, timeout: 3 s}
        - ramp_current: {to: 0.67 A, duration: 0.05 s}
        - hold: {duration: 1.2 s}
        - sample_scale: {samples: 3, wait_stable: true, timeout: 3 s}
        - ramp_current: {to: 1 A, duration: 0.05 s}
        - hold: {duration: 1.2 s}
        - sample_scale: {samples: 3, wait_stable: true, timeout: 3 s}
        - ramp_current: {to: 0 A, duration: 0.1 s}
        - release: {}
  - pose: {foot: [13 cm, -17 cm], speed: 0.3 m/s}
  - repeat:
      times: 3
      steps: *staircase
expectations:
  default: {criterion: en}
