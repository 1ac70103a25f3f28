# yaml-language-server: $schema=../../../schemas/rig.schema.json
# The built-in simulated bench: twins of two AK60-6 V3.0 (MIT mode, CAN ids 104 and 105) on a
# python-can virtual bus, a crane scale and an ESP32 (stage N, capstans B and C) on ptys.
# `port: auto` and `channel: auto` are filled in by the simulated bench when it starts.
rig: simulated-bench
description: Built-in twin of the paper's bench (no hardware).
simulated: true
operator: simulated-operator
can:
  interface: virtual
  channel: auto
  bitrate: 1000000
control_rate: 500 Hz
motors:
  A:
    id: 104
    protocol: mit-v3
    torque_constant: 0.78 N·m/A
    calibration: {offset: -90 deg, direction: 1}
    limits: {current: 4 A, torque: 3.5 N·m, position: [-4.0 rad, 4.0 rad], temperature: 70 °C}
    reply_timeout: 50 ms
  D:
    id: 105
    protocol: mit-v3
    torque_constant: 0.78 N·m/A
    calibration: {offset: -90 deg, direction: -1}
    limits: {current: 4 A, torque: 3.5 N·m, position: [-4.0 rad, 4.0 rad], temperature: 70 °C}
    reply_timeout: 50 ms
scale:
  kind: serial
  port: auto
  baudrate: 9600
  sign: -1
stage:
  port: auto
  baudrate: 115200
  axes:
    N: {steps_per_mm: 640, travel: [0 mm, 200 mm], speed: 60 mm/s}
    B: {steps_per_mm: 100, travel: [64 mm, 273 mm], speed: 50 mm/s}
    C: {steps_per_mm: 100, travel: [64 mm, 273 mm], speed: 50 mm/s}
geometry: {A: 10 cm, B: 20 cm, C: 20 cm, D: 10 cm, E: 5 cm, N: 10 cm}
limits:
  condition_number_max: 10
  foot_force_max: 250 N
  hold_while_prompting: 60 s    # longest a current is held waiting for a person (thermal)
# Twin physics (benchrig.sim.WorldParams): gearbox Coulomb friction and viscous damping of a
# real AK60-6; the twin's true torque constant and calibration are the rig's own by default.
sim:
  friction_nm: 0.02
  damping_nm_s_per_rad: 0.05
