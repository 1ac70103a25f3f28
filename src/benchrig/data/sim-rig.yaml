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
    walk_kp: 160
    walk_kd: 1.2
  D:
    id: 105
    protocol: mit-v3
    torque_constant: 0.78 N·m/A
    calibration: {offset: -90 deg, direction: -1}
    limits: {current: 4 A, torque: 3.5 N·m, position: [-4.0 rad, 4.0 rad], temperature: 70 °C}
    reply_timeout: 50 ms
    walk_kp: 160
    walk_kd: 1.2
scale:
  kind: serial
  port: auto
  baudrate: 9600
  sign: -1
stage:
  port: auto
  baudrate: 115200
  # The board answers in milliseconds (0.5 s is the default wait); the twin answers from a
  # thread of this same process, which a loaded host can starve for longer.
  reply_timeout: 2 s
  axes:
    N: {steps_per_mm: 640, travel: [0 mm, 200 mm], speed: 60 mm/s}
    B: {steps_per_mm: 100, travel: [64 mm, 273 mm], speed: 50 mm/s}
    C: {steps_per_mm: 100, travel: [64 mm, 273 mm], speed: 50 mm/s}
geometry: {A: 10 cm, B: 20 cm, C: 20 cm, D: 10 cm, E: 5 cm, N: 10 cm}
limits:
  condition_number_max: 10
  foot_force_max: 250 N
  hold_while_prompting: 60 s    # longest a current is held waiting for a person (thermal)
  prediction_sensitivity_max: 5 %   # warn when 1 mm of foot error moves a prediction more
# The paper's supply: 24 V for the AK60-6 drivers, bus current limited to 1 A, shared by both.
# Phase resistance 0.3 ohm and 2.4 W per driver at stall are assumed AK60-6 figures (defaults).
supply: {voltage: 24 V, current_limit: 1 A}
# What the bench knows of its own errors (standard uncertainties; the defaults of a rig file
# without this block, except friction and noise): link lengths 1 mm each, each motor's
# calibration offset 0.5 deg, the torque constant 5 % common to both motors (it cancels in ratios
# to the baseline), the gearboxes' static friction not measured (no correction, u = 0.02 N·m:
# the prediction stays J^-T tau of the reported currents; a calibrated rig states its value and
# the prediction subtracts it), and the scale: one reading's noise (its display step, 0.1 kg, is
# the scale's resolution above) and no stated accuracy beyond it.
uncertainty:
  method: linear
  link_length: 1 mm
  calibration_offset: 0.5 deg
  torque_constant: 5 %
  friction: {value: 0 N·m, u: 0.02 N·m}
  scale: {noise: 0.3 N, accuracy: 0 N}
# Twin physics (benchrig.sim.WorldParams): gearbox Coulomb friction and viscous damping of a
# real AK60-6; the twin's true torque constant and calibration are the rig's own by default.
# ground (benchrig.sim.GroundParams): the horizontal rail a walking foot drags its load on. The
# leg (1.2 kg) hangs on its vertical rail with a 20 N preload: 31.8 N of normal force in the
# stance. Rubber foot on the carriage's rubber tread (static 1.2, kinetic 1.1, the textbook
# rubber on rubber); the carriage rolls on a one-way linear bearing.
sim:
  ground:
    leg_mass_kg: 1.2
    preload_n: 20
    foot_static_friction: 1.2
    foot_kinetic_friction: 1.1
    carriage_mass_kg: 0.4
    carriage_friction: 0.005
    engagement_m: 0.003
  friction_nm: 0.02
  damping_nm_s_per_rad: 0.05
