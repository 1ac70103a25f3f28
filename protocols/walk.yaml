# yaml-language-server: $schema=../schemas/protocol.schema.json
# Walk the foot around a stance-and-swing path, a few cycles in the "search" geometry (long
# passive links, no ground link: the largest workspace) and in the "rescue" geometry of the
# paper's biped (B and C retracted to 18 cm, ground link extended to 13 cm: more pulling force).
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
