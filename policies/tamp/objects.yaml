# The TAMP policy's predefined object set: what it knows how to grasp and where it can place.
# This file is data on purpose: the evolution engineer extends the set (add a type) and adapts
# grasp parameters per type without touching code. Lengths in metres, angles in radians.
# Measured on LIBERO's meshes (libero_goal scene, collision-geom boxes and downward rays).
# Bump `version` on every change (the card's historical statistics refer to it).
version: 5

# The arm as obstacle footprints when choosing among grasp candidates (policies/tamp/geometry.py):
# fingers, palm and wrist, each with its bottom height relative to the grip site; measured on the
# Panda's collision geoms in LIBERO. The wrist points back toward the robot base.
hand: {half_span: 0.09, half_width: 0.035, palm_bottom: 0.04,
       finger_reach: 0.062, finger_half_width: 0.012, finger_bottom: -0.008,
       wrist_back: 0.11, wrist_front: 0.03, wrist_radius: 0.047, wrist_bottom: 0.15, base_xy: [-0.66, 0.0],
       min_gap: 0.01, unknown_radius: 0.04, unknown_height: 0.30,
       reach_x: [-0.40, 0.03], reach_y: 0.35,
       drawer_wall: 0.055, drawer_wall_thickness: 0.008, drawer_front_depth: 0.045}

# Movable objects: a type here has a grasp model, so the planner marks instances `graspable`.
objects:
  akita_black_bowl:
    description: black bowl, 10.7 cm wide and 5.2 cm tall (wider than the 8 cm hand); held by its rim
    stackable: true
    support_height: 0.007    # inner bottom above the body origin: where a carried object rests
    support_radius: 0.045
    footprint_radius: 0.054
    height: 0.052
    grasp:
      offset: [-0.047, 0.0, 0.040]  # rim on the robot side (-x), 1.2 cm below the rim top, world frame
      yaw: 1.5708                   # fingers separate along world x, straddling the rim wall
      align_to_object: false        # a bowl is round: the grasp ignores its perceived yaw
      # rim points to try, in order: robot side, -y / +y sides, diagonals, then toward the corners of
      # a drawer (the only grasps whose fingers fit between its walls), then the far side
      turns: [0.0, 1.5708, -1.5708, 0.7854, -0.7854, -0.6283, -2.5133, 0.6283, 2.5133, 3.1416]
      approach_height: 0.08
      lift_height: 0.12
    place:
      rest_height: 0.0              # body origin above the surface it rests on
  plate:
    description: flat plate, 13.7 cm wide and 1.9 cm tall; a support more than a thing to carry
    stackable: true
    support_height: 0.005
    support_radius: 0.06
    footprint_radius: 0.069
    height: 0.016
    grasp:
      offset: [-0.063, 0.0, 0.006]
      yaw: 1.5708
      align_to_object: false
      turns: [0.0, 1.5708, -1.5708]
      approach_height: 0.08
      lift_height: 0.12
    place:
      rest_height: 0.0025
  cream_cheese:
    description: cream-cheese box, 8.2 x 4.2 x 1.8 cm; grasped across its 4.2 cm side
    stackable: false
    support_height: 0.009
    support_radius: 0.03
    footprint_radius: 0.041
    height: 0.009
    grasp:
      offset: [0.0, 0.0, 0.0]
      yaw: 0.0                      # relative to the object's yaw: fingers along its short (local y) axis
      align_to_object: true
      turns: [0.0]
      approach_height: 0.08
      lift_height: 0.12
    place:
      rest_height: 0.009
  butter:
    description: butter block, 7.6 x 4.0 x 1.7 cm (LIBERO's mesh); grasped across its 4.0 cm side
    stackable: false
    support_height: 0.0087
    support_radius: 0.03
    footprint_radius: 0.043
    height: 0.0087
    grasp:
      offset: [0.0, 0.0, 0.0]
      yaw: 0.0                      # fingers along its short (local y) axis
      align_to_object: true
      turns: [0.0]
      approach_height: 0.08
      lift_height: 0.12
    place:
      rest_height: 0.0087
  chocolate_pudding:
    description: >-
      chocolate-pudding box, 8.0 x 4.6 x 2.7 cm (LIBERO's mesh); grasped across its 4.6 cm side, 6 mm above
      its centre, so that set beside something lower (butter in a pan) the fingertips pass over it
    stackable: false
    support_height: 0.0143
    support_radius: 0.03
    footprint_radius: 0.046
    height: 0.0143
    grasp:
      offset: [0.0, 0.0, 0.006]
      yaw: 0.0
      align_to_object: true
      turns: [0.0]
      approach_height: 0.08
      lift_height: 0.12
    place:
      rest_height: 0.0131
  chefmate_8_frypan:
    description: >-
      frying pan, a 20.6 cm basin (walls 4.2 cm) with a 13 cm handle along its local +x (2.6 cm wide,
      rising from 3.3 to 5.9 cm); wider than the hand, so it is held by the handle. Light (50 g): held
      15 cm from its centre it tips 4-8 deg while carried, and what lies in it stays (measured on lh02,
      butter and pudding in it, 3 of 3 placements kept On)
    stackable: true
    carrier: true                  # picked up with what lies in it
    # LIBERO's On(item, pan) wants the item within 3 cm of the pan's origin and touching it: butter
    # (4.0 cm wide) and pudding (4.6 cm) fit side by side across the basin, long axes along the handle,
    # at these two spots; an item set at the centre leaves room for nothing else.
    load_spots: [[0.0, -0.023], [0.0, 0.023]]
    support_height: 0.013          # the basin's floor above the body origin
    support_radius: 0.03           # LIBERO's On(item, pan): within 3 cm of the basin centre
    footprint_radius: 0.105
    height: 0.042
    grasp:
      offset: [0.20, 0.0, 0.044]   # the handle's middle, object frame
      yaw: 0.0                     # fingers across the handle (along the object's y)
      align_to_object: true
      turns: [0.0]                 # one handle
      approach_height: 0.08
      lift_height: 0.10
    place:
      rest_height: 0.003
      # the handle swings 20 cm with the pan's yaw, so the pan may be turned where it is set down:
      # kept as lh02 starts it, the stove puts the handle at y ~0.40, past the arm's comfortable reach
      spins: [0.0, -1.5708, 1.5708, 3.1416]

# Fixtures: not graspable; their named regions are place targets, addressed as
# <fixture instance>_<region> (LIBERO's site names), e.g. flat_stove_1_cook_region. `offset` is the
# region centre in the fixture's frame (its perceived yaw applied); its z is the surface height.
# `place_half_size`: how far from the centre an origin may be set (the goal box, less the object's
# own radius from the walls: a bowl is 10.7 cm wide in a 15 cm deep drawer). A receptacle with a `joint` is reachable only when that joint reads below `open_below`; its
# interior moves `slide` metres (fixture frame) per unit of joint value.
fixtures:
  main_table:
    regions:
      table: {kind: surface, roomy: true, offset: [0.0, 0.0, 0.0], half_size: [0.5, 0.6]}
  flat_stove:
    # LIBERO's On for the cook region holds while the origin is within 5 cm of its centre either way
    # (measured: a moka pot set over a 1 cm grid there); the goal box keeps 5 mm inside that
    regions:
      cook_region: {kind: surface, offset: [0.150, 0.0, 0.020], half_size: [0.075, 0.075],
                    place_half_size: [0.045, 0.045]}
  wooden_cabinet:
    # the carcass (drawers closed inside it, handles 2.5 cm proud of its front) up to its top plate.
    # front_height: each handle bar's centre over its drawer's floor (LIBERO's handle geoms: 1.9, 1.5 and
    # 1.6 cm for top, middle and bottom); a closed handle stands at the body's front face (within 2 mm)
    body: {offset: [0.004, 0.004], half_size: [0.127, 0.108], top: 0.224}
    regions:
      top_side: {kind: surface, offset: [0.0035, 0.0157, 0.223], half_size: [0.12, 0.09]}
      top_region: {kind: receptacle, place_half_size: [0.02, 0.015], joint: top_level, open_below: -0.14, slide: [0.0, 1.0, 0.0], front_height: 0.017, offset: [0.0033, 0.0113, 0.165], half_size: [0.10, 0.075]}
      middle_region: {kind: receptacle, place_half_size: [0.02, 0.015], joint: middle_level, open_below: -0.14, slide: [0.0, 1.0, 0.0], front_height: 0.017, offset: [0.0033, 0.0113, 0.095], half_size: [0.10, 0.075]}
      bottom_region: {kind: receptacle, place_half_size: [0.02, 0.015], joint: bottom_level, open_below: -0.14, slide: [0.0, 1.0, 0.0], front_height: 0.017, offset: [0.0033, 0.0113, 0.025], half_size: [0.10, 0.075]}
  wine_rack:
    # Two shelves tilted ~33 deg, rising away from their front lip, on a centre post (the fixture's
    # frame: shelves rise toward +y). A bottle stood on a shelf topples off; laid along the slope with
    # its base against the lip (tilted ~51 deg from vertical) it rests there and LIBERO's On holds
    # (measured: teleported there, 6 of 6 x offsets within 8 cm of the centre). The post rises
    # through the top shelf's middle (to 0.33 m), so a hand laying a bottle there hits it: one bay
    # each side of it. `offset`: where the laid bottle's base goes (LIBERO's top_region site + 3 cm up,
    # 1 cm toward the slope).
    body: {offset: [0.0, 0.0], half_size: [0.134, 0.127], top: 0.328}
    regions:
      top_region: {kind: cradle, offset: [0.0, -0.07, 0.247], half_size: [0.10, 0.05],
                   lay_axis: [0.0, 0.777, 0.629], lay_bays: [-0.06, 0.07]}
