# yaml-language-server: $schema=../schemas/protocol.schema.json
# The paper's static pull test (Harris et al., Results): "the testbed measured the horizontal
# forces at the start of the stance portion of a sample footpath. The workspace was searched to
# find where the stance portion of the footpath would have the greatest average pushing force."
# For each configuration: pose the foot at the start of that configuration's best 80 mm stance,
# clamp it to the rail, ramp both motors to 1 A in the direction that tensions the crane scale,
# hold, sample the scale, ramp down, release; "The test was repeated 5 times."
#
# The conventions the paper leaves open, stated here (chosen on physical grounds, not fitted to
# the paper's forces):
# - direction +x: the end where the stance starts. The paper does not say which way the leg
#   walks. In a stance the foot pushes the ground backwards and moves backwards relative to the
#   body, so the motors do positive work on the ground (the paper's dragging criterion
#   "τ_A q̇_A > 0, τ_D q̇_D > 0": F · v_foot > 0). This pull tensions the scale's cable with F_x of
#   the rig's scale sign; the foot pushes the ground that way and sweeps that way in the stance.
#   Both shipped rigs have scale sign -1: the stance sweeps towards -x and starts at its +x end.
# - clearance 30 mm: a "sample footpath" has a swing above its stance; the swing of the shipped
#   walk (30 mm) must fit above the stance inside the usable workspace.
# - kappa_max 6 (the rig allows 10): a force F = J^-T τ amplifies a relative error of the torques
#   by up to the condition number, so 6 keeps a 5 % torque-constant error below 30 % in any
#   direction, and the stance off the singular edge where max F_x diverges.
# - resolution 1 mm: the grid on which the paper's workspace areas reproduce; the search is then
#   refined in continuous coordinates, so the pose does not depend on the grid.
# - 1 A is each motor's phase current. The paper limited the bus current to 1 A; with the
#   simulated rig's 24 V / 1 A supply the report says which limit bound the torque in each repeat.
# Verdicts are on the normalised error E_n (k = 2) with the prediction's propagated uncertainty
# and the measurement's; the report also gives the predicted ratios at the stance's other end.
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
      stance_start: {stride: 80 mm, direction: +x, clearance: 30 mm, kappa_max: 6, resolution: 1 mm}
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
  default: {criterion: en}
  marginal_band: 20 %
published:
  baseline: {force: 58 N, uncertainty: 1 N, source: "Harris et al., pull test at 1 A bus current"}
  retracted-BC: {force: 91 N, uncertainty: 1 N, source: "Harris et al."}
  elongated-N: {force: 106 N, uncertainty: 2 N, source: "Harris et al."}
