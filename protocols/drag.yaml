# yaml-language-server: $schema=../schemas/protocol.schema.json
# The paper's biped drag, on the bench: the leg in its rescue geometry (B and C retracted to
# 18 cm, the ground link extended to 13 cm) walks on the rail's carriage and drags a 5 lb
# (2.27 kg) load through the crane scale for six stance-and-swing cycles.
#
# The scale in series reads what it takes to drag the load: mu x its weight while it slides,
# not its weight. "At least 5 lb of drag" with a 5 lb load therefore needs a surface on which
# dragging the load takes its full weight or more; this test drags it on a rubber mat (rubber
# on rubber, static 1.2, kinetic 1.1: about 24.5 N while it slides). On a floor with mu 0.5 the
# same load reads about 11 N and drag_force below would fail.
#
# The stance is the paper's second criterion for dragging (stance: friction): the flat stroke
# with the greatest mean F_x the foot can push without slipping at F_x = 0.8 F_N, where the
# normal force the grip needs costs the motors torque too. At the pull test's max-|F_x| stance
# pressing down is expensive: there this drag needs more torque of motor D than the rig's 4 A
# give, and motor A brakes all through the stance. Here both motors drive it (the third
# criterion, work_alignment) and the stance stays flat at its speed (the first).
protocol: drag
description: Drag a 5 lb load in the rescue geometry, on the rail's carriage through the scale.
configurations:
  - name: rescue
    preset: baseline
    lengths: {B: 18 cm, C: 18 cm, N: 13 cm}
steps:
  - set_geometry: {}
  - follow_path:
      stance: {stride: 80 mm, kappa_max: 6, friction: 0.8}
      stance_duration: 1.5 s
      swing_duration: 0.8 s
      swing_height: 20 mm
      cycles: 6
      load: {mass: 5 lb, static_friction: 1.2, kinetic_friction: 1.1}
expectations:
  walking:
    # The largest error is a single moment and spreads run to run on the twin: 4.7-7.2 mm in
    # five runs on a loaded host (2026-12-16; RMS 1.8-2.6 mm; the rare 20-45 mm transients
    # before were the twin obeying its frames late). 10 mm holds the spread; a leg at 40 %
    # torque misses it by 70 mm.
    tracking: {rms: 3 mm, max: 10 mm}
    stance_flatness: {rms: 10 mm/s}
    stance_speed: {band: 10 %}
    work_alignment: {min: 80 %}
    no_slip: {mu: 1.1}
    drag_force: {min: 5 lb}
  marginal_band: 5 %
