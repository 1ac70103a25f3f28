# yaml-language-server: $schema=../../schemas/rig.schema.json
# The paper's plywood testbed as a twin, to rehearse a protocol before touching the bench: the
# same motors, limits, manual crane scale (read off its display and typed), hand clamp and
# links moved by hand between bolt holes, on the simulated rig. `operator: null`: nobody
# simulated answers, a person at the terminal does (as `benchrig run --rehearse`); the twin
# does the physical part (clamps, moves links) once they confirm.
rig: paper-testbed-twin
description: Twin of the plywood five-bar testbed of Harris et al., for rehearsals.
simulated: true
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
    limits: {current: 3 A, torque: 2.5 N·m, position: [-4 rad, 4 rad], temperature: 70 °C}
    reply_timeout: 50 ms
  D:
    id: 105
    protocol: mit-v3
    torque_constant: 0.78 N·m/A
    calibration: {offset: -90 deg, direction: -1}
    limits: {current: 3 A, torque: 2.5 N·m, position: [-4 rad, 4 rad], temperature: 70 °C}
    reply_timeout: 50 ms
scale:
  kind: manual
  sign: -1
  resolution: 0.1 kg
clamp: prompt
geometry: {A: 10 cm, B: 20 cm, C: 20 cm, D: 10 cm, E: 5 cm, N: 10 cm}
limits:
  condition_number_max: 10
  foot_force_max: 200 N
  hold_while_prompting: 60 s
operator: null
sim:
  friction_nm: 0.02
  damping_nm_s_per_rad: 0.05
