# yaml-language-server: $schema=../schemas/protocol.schema.json
# Walk the foot around a stance-and-swing path, a few cycles in the "search" geometry (long
# passive links, no ground link: the largest workspace) and in the "rescue" geometry of the
# paper's biped (B and C retracted to 18 cm, ground link extended to 13 cm: more pulling force).
# The foot walks in the air (the leg on its locked vertical rail): the checks are the paper's
# first criterion (a flat stance at constant speed), tracking of the planned foot path, and
# the third (each motor's torque and joint velocity of one sign through the stance). In the
# air that last one says the motors drive the leg and never brake it; under a load the normal
# force makes one motor brake while the other drives (protocols/drag.yaml).
protocol: walk
description: Stance-and-swing foot path in search mode and in rescue mode.
configurations:
  - name: search
    preset: baseline
    lengths: {B: 27 cm, C: 27 cm, N: 0 cm}
  - name: rescue
    preset: baseline
    lengths: {B: 18 cm, C: 18 cm, N: 13 cm}
steps:
  - set_geometry: {}
  - follow_path:
      stance: {stride: 80 mm, kappa_max: 6}
      stance_duration: 1 s
      swing_duration: 0.6 s
      swing_height: 30 mm
      cycles: 3
expectations:
  walking:
    tracking: {rms: 2 mm, max: 5 mm}
    stance_flatness: {rms: 10 mm/s}
    stance_speed: {band: 10 %}
    work_alignment: {min: 80 %}
