# yaml-language-server: $schema=../../schemas/rig.schema.json
# The paper's biped on its boom arm, simulated: four AK60-6 V3.0 twins (MIT mode) on one python-can
# virtual bus (left leg ids 104 and 105, right leg 106 and 107), each foot on its own rail
# carriage, the crane scale on the cable both carriages pull the load by, and the ESP32 driving
# the N stage and the B and C capstans of both legs (64-273 mm). `port: auto` and
# `channel: auto` are filled in by the simulated bench when it starts.
rig: simulated-biped
description: Twin of the paper's biped (two legs, four motors, no hardware).
simulated: true
operator: simulated-operator
can:
  interface: virtual
  channel: auto
  bitrate: 1000000
# Four motors, a command and a reply each per cycle: 2000 frames/s at 250 Hz (32 % of the
# 1 Mbit/s bus, which carries at most 6250 extended frames/s with worst-case bit stuffing; up to
# 781 Hz fits). The bus would carry 500 Hz (4000 frames/s); the twins of four motors and two
# feet on one loaded 2-core host do not: at 500 Hz the replies lagged (p99 43 ms) and a drag
# aborted on a current limit, at 250 Hz they keep up (p99 7 ms).
control_rate: 250 Hz
legs:
  left:
    motors:
      A:
        id: 104
        calibration: {offset: -90 deg, direction: 1}
        limits: {current: 4 A, torque: 3.5 N·m, position: [-4.0 rad, 4.0 rad], temperature: 70 °C}
        walk_kp: 160
        walk_kd: 1.2
      D:
        id: 105
        calibration: {offset: -90 deg, direction: -1}
        limits: {current: 4 A, torque: 3.5 N·m, position: [-4.0 rad, 4.0 rad], temperature: 70 °C}
        walk_kp: 160
        walk_kd: 1.2
  right:
    motors:
      A:
        id: 106
        calibration: {offset: -90 deg, direction: 1}
        limits: {current: 4 A, torque: 3.5 N·m, position: [-4.0 rad, 4.0 rad], temperature: 70 °C}
        walk_kp: 160
        walk_kd: 1.2
      D:
        id: 107
        calibration: {offset: -90 deg, direction: -1}
        limits: {current: 4 A, torque: 3.5 N·m, position: [-4.0 rad, 4.0 rad], temperature: 70 °C}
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
  # The twin answers from a thread of this same process, which a loaded host can starve.
  reply_timeout: 2 s
  axes:
    left.N: {steps_per_mm: 640, travel: [0 mm, 200 mm], speed: 60 mm/s}
    left.B: {steps_per_mm: 100, travel: [64 mm, 273 mm], speed: 50 mm/s}
    left.C: {steps_per_mm: 100, travel: [64 mm, 273 mm], speed: 50 mm/s}
    right.N: {steps_per_mm: 640, travel: [0 mm, 200 mm], speed: 60 mm/s}
    right.B: {steps_per_mm: 100, travel: [64 mm, 273 mm], speed: 50 mm/s}
    right.C: {steps_per_mm: 100, travel: [64 mm, 273 mm], speed: 50 mm/s}
geometry: {A: 10 cm, B: 20 cm, C: 20 cm, D: 10 cm, E: 5 cm, N: 10 cm}
limits:
  condition_number_max: 10
  foot_force_max: 250 N
# The 24 V supply of the four drivers (a biped's: 4 A).
supply: {voltage: 24 V, current_limit: 4 A}
# Twin physics as the one-leg twin's (benchrig/data/sim-rig.yaml), for each leg; both feet walk
# on one floor (one carriage, cable, scale and load), integrated in lockstep, the floor's contacts
# at 1 ms (the one-leg twin's 0.25 ms, for two legs, is more than a loaded 2-core host keeps up
# with beside four motors' command streams).
sim:
  ground_step_s: 0.001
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
