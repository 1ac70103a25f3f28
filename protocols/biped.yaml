# yaml-language-server: $schema=../schemas/protocol.schema.json
# The paper's biped on its boom arm: walk in search mode (B and C extended, N retracted), morph to
# rescue mode (B = C = 18 cm, N = 13 cm) with every motor holding its leg at a pose that stays
# usable all through the change, then drag a 5 lb load. Run it on the simulated biped with
# `benchrig run protocols/biped.yaml --rig protocols/rigs/sim-biped.yaml`.
#
# Conventions the paper leaves open: the legs alternate (each half a cycle after the other);
# the search walk is walk.yaml's stance and swing, the drag is drag.yaml's (a stance placed for
# dragging at F_x = 0.8 F_N, starting at its +x end so the foot pushes the way that tensions the
# scale's cable); on the twin both feet walk on one floor (one carriage under the body, its cable
# through the crane scale to the one load on a rubber mat: static 1.2, kinetic 1.1), so a foot
# alone in its stance drags the whole load and the two share it in double support. Work
# alignment is judged in search mode only: in rescue mode's double support the legs share the
# load, and the trailing leg's motor A brakes (about a fifth of its stance core on the twin).
protocol: biped
description: Walk 3 cycles in search mode, morph to rescue mode, drag a 5 lb load 3 cycles.
configurations:
  - name: search
    preset: baseline
    lengths: {B: 27 cm, C: 27 cm, N: 0 cm}
    expect_walking:
      work_alignment: {min: 80 %}
    steps:
      - set_geometry: {}
      - gait:
          stance: {stride: 80 mm, kappa_max: 6}
          stance_duration: 1 s
          swing_duration: 0.6 s
          swing_height: 30 mm
          cycles: 3
          phase_offset: 0.5
  - name: rescue
    preset: baseline
    lengths: {B: 18 cm, C: 18 cm, N: 13 cm}
    expect_walking:
      tracking: {rms: 3 mm, max: 6 mm}
      drag_force: {min: 5 lb}
      no_slip: {mu: 1.1}
    steps:
      - morph: {}
      - gait:
          stance: {stride: 80 mm, kappa_max: 6, friction: 0.8}
          stance_duration: 1.5 s
          swing_duration: 0.8 s
          swing_height: 20 mm
          cycles: 3
          phase_offset: 0.5
          load: {mass: 5 lb, static_friction: 1.2, kinetic_friction: 1.1}
expectations:
  walking:
    tracking: {rms: 2 mm, max: 5 mm}
    stance_flatness: {rms: 10 mm/s}
    stance_speed: {band: 10 %}
  marginal_band: 5 %
