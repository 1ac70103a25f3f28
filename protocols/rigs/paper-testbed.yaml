# yaml-language-server: $schema=../../schemas/rig.schema.json
# The paper's plywood testbed: two AK60-6 V3.0 on a USB-CAN adapter, links changed by moving
# bolts between holes (operator prompts), the foot clamped to the rail by hand, and an ASANI mini
# crane scale (300 kg) with no data port, read off its display by the operator.
# Check every value against your bench before the first run: CAN ids, calibration, limits.
rig: paper-testbed
description: Plywood five-bar testbed of Harris et al., static pull test.
simulated: false
can:
  interface: slcan            # a CANable-style USB-CAN adapter; socketcan: {interface: socketcan, channel: can0}
  channel: /dev/ttyACM0
  bitrate: 1000000
  options: {tty_baudrate: 115200}
control_rate: 500 Hz
motors:
  A:
    id: 104
    protocol: mit-v3
    torque_constant: 0.78 N·m/A   # KV80 output side: 3 N·m / 3.8 A rated; not 0.068 (that is KV140, rotor side)
    calibration: {offset: -90 deg, direction: 1}   # motor zero with link A pointing straight down
    limits: {current: 3 A, torque: 2.5 N·m, position: [-4 rad, 4 rad], temperature: 70 °C}
    reply_timeout: 50 ms
  D:
    id: 105
    protocol: mit-v3
    torque_constant: 0.78 N·m/A
    calibration: {offset: -90 deg, direction: -1}  # mounted facing the other way
    limits: {current: 3 A, torque: 2.5 N·m, position: [-4 rad, 4 rad], temperature: 70 °C}
    reply_timeout: 50 ms
scale:
  kind: manual
  sign: -1                      # the cable is tensioned when the foot pushes towards -x
  resolution: 0.1 kg
clamp: prompt
geometry: {A: 10 cm, B: 20 cm, C: 20 cm, D: 10 cm, E: 5 cm, N: 10 cm}
limits:
  condition_number_max: 10
  foot_force_max: 200 N
  hold_while_prompting: 60 s    # longest a current is held waiting for a person (thermal)
  prediction_sensitivity_max: 5 %   # warn when 1 mm of foot error moves a prediction more
# The paper: "A 24 V power supply is used for the AK60-6 V3.0 motors", bus current limited to 1 A.
supply: {voltage: 24 V, current_limit: 1 A}
# What this bench knows of its own errors, as standard uncertainties (these are the defaults:
# replace them with measured ones; `benchrig calibrate` writes fitted values into the motors and
# their uncertainties here, per motor). Per item: link_length: {B: 2 mm}, torque_constant:
# {A: 3 %, D: 4 %} (independent), friction: {A: {value: .., u: ..}, D: ...}.
uncertainty:
  method: linear                 # or monte-carlo
  link_length: 1 mm              # holes drilled by hand: each link ± 1 mm
  calibration_offset: 0.5 deg    # each motor's zero against its link
  torque_constant: 5 %           # one datasheet value for both motors: common, cancels in ratios
  friction: {value: 0 N·m, u: 0 N·m}
  scale: {noise: 0 N, accuracy: 0 N}   # read by eye: the display step (resolution) only
operator: null
