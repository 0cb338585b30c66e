# The default scene family. Every random quantity is listed with its range:
# [lo, hi] is drawn uniformly per scene, a single number is fixed, {option: weight} is a
# weighted choice. Units: metres, degrees where a name ends in _deg.

family: "default"
builder: "room"
description: >-
  An indoor room with windows, glass doors, floor-to-ceiling partitions and coplanar rows of
  panes; handheld and robot camera heights; day and night.

# camera placement and intrinsics
camera:
  # horizontal field of view in degrees; fixed at the real camera's (fx 1250 px at 1280 px) because
  # the network has no intrinsics input; a [lo, hi] range randomises focal length
  fov_x_deg: 54.22489285591147
  # image width / height the visibility check assumes (the real 1280 x 1024 sensor)
  aspect_ratio: 1.25
  # camera height band: handheld or robot-mounted
  height_mode: {handheld: 0.5, robot: 0.5}
  # camera height above the floor, handheld
  height_handheld_m: [1.2, 1.8]
  # camera height above the floor, robot-mounted
  height_robot_m: [0.4, 0.8]
  # perpendicular distance from the camera to the plane of the aimed glass
  distance_to_glass_m: [0.4, 6.0]
  # horizontal angle between the aimed glass's normal and the line from the camera to the aim point
  # (0 = square on)
  oblique_angle_deg: [-55.0, 55.0]
  # under ceiling-like glass: the heading (from +z towards +x) in which the camera stands off from
  # below the aim point, by the oblique angle
  overhead_offset_heading_deg: [-180.0, 180.0]
  # horizontal turn of the optical axis away from the aim point
  yaw_jitter_deg: [-15.0, 15.0]
  # elevation of the optical axis above horizontal, handheld
  pitch_handheld_deg: [-20.0, 15.0]
  # elevation of the optical axis above horizontal, robot-mounted
  pitch_robot_deg: [-5.0, 25.0]
  # rotation about the optical axis
  roll_deg: [-3.0, 3.0]
  # how far from the centre of the aimed glass the aim point lies, as a fraction of its half width
  # and half height (a multi-plane view's point on the second plane: from that pane's point nearest
  # to the aim point)
  aim_extent: [0.0, 0.8]
  # the optical axis runs along the aimed glass's plane (down a corridor, along a facade) instead of
  # towards the aim point (probability in [0, 1])
  along_glass_probability: 0.0
  # least fraction of the image that glass (ignoring occluders) must cover
  min_glass_fraction: 0.03
  # the view must show several glass planes (corner, oblique and along-the-wall views): enough
  # distinct planes are the first hit of the visibility test's grid of rays, and the camera steps
  # back from a chord between the aim point and a point on a pane of another plane so that both are
  # in view (under ceiling glass it turns towards that pane instead); demanded only where the scene
  # has several planes, and of the first multi_plane_attempts draws (probability in [0, 1])
  multi_plane_probability: 0.6
  # distinct glass planes a view that must show several shows at least (one fewer after each equal
  # share of multi_plane_attempts, down to 2; never more than the scene has)
  multi_plane_min: [2, 3]
  # how far the optical axis of such a view under ceiling glass turns from the aim point towards the
  # other plane's pane (0: not at all, 1: straight at it)
  second_aim_weight: [0.3, 0.7]
  # camera draws that demand several planes; later draws accept a view of one plane
  multi_plane_attempts: 40
  # camera draws before falling back to a square-on view
  max_attempts: 64

# room shell
room:
  # room extent along x
  width_m: [4.0, 10.0]
  # room extent along z
  depth_m: [4.0, 12.0]
  # floor to ceiling
  height_m: [2.5, 3.6]

# glass panes, frames and mullions
panes:
  # glass panes in the scene
  count: [1, 10]
  # kinds of glass element, drawn until the pane count is used up: window_band (a row of windows
  # separated by mullions in an outer wall), door (glass door leaves in an outer wall), partition (a
  # floor-to-ceiling glass wall across the room; at most one)
  elements: {window_band: 0.45, door: 0.2, partition: 0.35}
  # panes side by side in one window band
  window_panes: [1, 5]
  # width of one window pane
  window_pane_width_m: [0.6, 1.6]
  # a window band runs from floor to ceiling (probability in [0, 1])
  window_full_height_probability: 0.25
  # height of a window opening above the floor
  window_sill_m: [0.3, 1.0]
  # height of a window opening (clipped to fit below the ceiling)
  window_height_m: [1.0, 2.2]
  # a tall window band is split by a transom into an upper and a lower row (coplanar) (probability
  # in [0, 1])
  window_transom_probability: 0.2
  # height of a transom's middle above the band's glass bottom, as a fraction of the glass height
  window_transom_height_fraction: [0.55, 0.75]
  # leaves of a glass door
  door_leaves: [1, 2]
  # width of one door leaf
  door_width_m: [0.8, 1.1]
  # height of a door leaf (clipped below the ceiling)
  door_height_m: [2.0, 2.4]
  # height of the solid rail at the foot of a glass door leaf
  door_kick_rail_m: [0.05, 0.25]
  # panes side by side in a partition
  partition_panes: [2, 6]
  # width of one partition pane
  partition_pane_width_m: [0.8, 1.6]
  # where a partition across the room stands, as a fraction of the room's extent across it
  partition_position: [0.35, 0.65]
  # partition panes are butt-jointed without mullions (probability in [0, 1])
  partition_frameless_probability: 0.3
  # a partition stands on a solid base instead of reaching the floor (probability in [0, 1])
  partition_base_probability: 0.25
  # height of a partition's solid base
  partition_base_height_m: [0.8, 1.1]
  # one partition pane is a door leaf (only without a base) (probability in [0, 1])
  partition_door_probability: 0.3
  # face width of frames around glass
  frame_width_m: [0.04, 0.1]
  # face width of mullions between panes
  mullion_width_m: [0.04, 0.1]
  # depth of frames and mullions across the glass
  frame_depth_m: [0.06, 0.15]
  # glass thickness; 0 = thin sheet
  thickness_m: 0.0
  # index of refraction of the glass
  ior: [1.45, 1.55]
  # how far the transmittance departs from white towards green/blue
  tint_strength: [0.0, 0.08]
  # where the tint lies within its tint_color: float_glass from green (0) to blue-grey (1), grey
  # from bluish (0) to neutral (1); bronze ignores it
  tint_hue: [0.0, 1.0]
  # glass surface roughness; 0 = clear
  roughness: 0.0
  # an element whose thickness_m is > 0 is a closed slab (dielectric) of that thickness, else a thin
  # sheet (probability in [0, 1])
  slab_probability: 1.0
  # hue of the tint: float_glass (green to blue-grey), grey or bronze
  tint_color: {float_glass: 1.0}
  # an element's glass has a reflective (solar-control) coating (probability in [0, 1])
  coated_probability: 0.0
  # reflectance at normal incidence of each face of coated glass (plain glass: 0.04), rendered as
  # the index of refraction with that Fresnel reflectance
  coated_reflectance: [0.1, 0.3]
  # cross-section of frames and mullions: box (a rectangular bar), beaded (a bar plus glazing beads
  # lapping over the glass edge on both faces), patch (frameless glass held by small plates at its
  # corners; used where an element allows it)
  frame_profile: {box: 1.0}
  # how far a glazing bead laps over the glass
  bead_width_m: [0.01, 0.025]
  # side of the square plates that clamp patch-held glass at its corners
  patch_plate_size_m: [0.05, 0.09]
  # a vertical pane carries a frosted band across its width (a separate coplanar pane of rough
  # glass: same plane, own pane id) (probability in [0, 1])
  frosted_band_probability: 0.0
  # height of a frosted band's centre above the floor
  frosted_band_center_m: [0.9, 1.6]
  # height of a frosted band
  frosted_band_height_m: [0.08, 0.5]
  # roughness of frosted glass
  frosted_roughness: [0.15, 0.5]
  # a pane is dirty or smudged: a slight uniform roughness (rough glass passes no direct sunlight in
  # the renderer: keep it rare on sunlit windows) (probability in [0, 1])
  dirt_probability: 0.0
  # roughness of a dirty pane
  dirt_roughness: [0.003, 0.03]
  # a pane carries stickers: opaque decals just off one face (not glass) (probability in [0, 1])
  sticker_probability: 0.0
  # stickers on a pane that has them
  sticker_count: [1, 4]
  # width of a sticker
  sticker_size_m: [0.05, 0.35]
  # height / width of a sticker
  sticker_aspect: [0.4, 1.5]
  # gap between a pane's stickers and its face
  sticker_offset_m: [0.001, 0.003]

# lights and exposure
lighting:
  # lighting condition: day (sun and sky), overcast (a bright grey sky, no sun) or night (interior
  # and street lights)
  mode: {day: 0.6, night: 0.4}
  # day sky radiance at the horizon
  sky_radiance: [0.5, 2.0]
  # night sky radiance
  night_sky_radiance: [0.0, 0.03]
  # overcast sky radiance at the horizon (the zenith is brighter)
  overcast_sky_radiance: [0.8, 3.0]
  # sun irradiance (day)
  sun_irradiance: [3.0, 10.0]
  # sun elevation above the horizon
  sun_elevation_deg: [10.0, 65.0]
  # the sun's azimuth is chosen so that it shines in through an outer glass element (probability in
  # [0, 1])
  sun_through_window_probability: 0.7
  # radiance of a ceiling panel
  ceiling_light_radiance: [5.0, 20.0]
  # side of a square ceiling panel
  ceiling_light_size_m: [0.3, 0.8]
  # distance between ceiling panels
  ceiling_light_spacing_m: [1.8, 3.2]
  # colour temperature of the ceiling lights
  color_temperature_k: [2700.0, 6500.0]
  # the ceiling lights are on in daylight too (always when no glass looks outside) (probability in
  # [0, 1])
  lights_on_by_day_probability: 0.4
  # linear value the log-average image radiance is exposed to (scene.exposure_ev)
  exposure_key: 0.18
  # random stops added to the exposure
  exposure_jitter_ev: [-0.5, 0.5]
  # brightness of the day sky's blue zenith (its white horizon: 1)
  day_zenith_brightness: [0.5, 1.0]
  # how much of the day sky's cloud pattern shows as cloud (0: none)
  cloud_cover: [0.0, 1.0]
  # turn of the sun's azimuth away from straight in through the element it shines through, in
  # radians
  sun_turn_rad: [-0.9, 0.9]
  # colour temperature of the sun
  sun_color_temperature_k: [4500.0, 6000.0]

# surface materials and textures
materials:
  # procedural numpy textures (false: plain colours)
  textures: true
  # side of each procedural texture in pixels
  texture_px: 128
  # floor finish
  floor: {wood: 0.35, tiles: 0.25, carpet: 0.2, concrete: 0.2}
  # wall finish
  walls: {plaster: 0.5, paint: 0.3, brick: 0.2}
  # frame finish: colour = a random painted colour
  frames: {aluminium: 0.4, white: 0.3, black: 0.2, wood: 0.1}
  # brightness of walls and ceiling
  wall_albedo: [0.45, 0.85]
  # brightness of the wall colour as a fraction of wall_albedo
  wall_shade: [0.9, 1.0]
  # how far each channel of the wall colour departs from its brightness (a fraction, drawn per
  # channel in [-chroma, chroma]; the same for the other *_chroma)
  wall_chroma: 0.08
  # brightness of painted frames (frames: colour)
  frame_paint_brightness: [0.08, 0.6]
  # chroma of painted frames
  frame_paint_chroma: 0.8
  # brightness of the fabric colours (seats, clothes, awnings)
  fabric_brightness: [0.05, 0.6]
  # chroma of the fabric colours
  fabric_chroma: 0.6
  # brightness of the plastic colours (furniture, bins, plant pots)
  plastic_brightness: [0.1, 0.8]
  # chroma of the plastic colours
  plastic_chroma: 0.4
  # brightness of the sticker colours
  decal_brightness: [0.02, 0.9]
  # chroma of the sticker colours
  decal_chroma: 0.7
  # how far each channel of a wood texture's colour departs from its brown (a fraction, drawn per
  # channel; the same for the other *_jitter)
  wood_jitter: 0.3
  # colours of floor tiles and paving, one picked per texture
  tile_colors: [[0.75, 0.75, 0.75], [0.5, 0.5, 0.5], [0.3, 0.3, 0.3]]
  # colour jitter of tiles and paving
  tile_jitter: 0.15
  # colour jitter of bricks
  brick_jitter: 0.25
  # colours of carpet, one picked per texture
  carpet_colors: [[0.12, 0.14, 0.2], [0.25, 0.22, 0.2], [0.2, 0.08, 0.07]]
  # colour jitter of carpet
  carpet_jitter: 0.3
  # brightness of concrete
  concrete_grey: [0.25, 0.5]
  # wall colours of the facades of buildings outside, one picked per texture
  facade_colors: [[0.55, 0.52, 0.47], [0.3, 0.3, 0.32], [0.45, 0.3, 0.22]]
  # colour jitter of a facade's wall
  facade_jitter: 0.2
  # colour jitter of a facade's windows
  facade_window_jitter: 0.3

# occluding furniture
furniture:
  # place furniture
  enabled: true
  # furniture items tried (fewer when the room is full)
  count: [2, 10]
  # kinds of furniture and distractors: bench, bin and car are street objects; crate is a
  # people-sized box
  kinds: {table: 0.25, chair: 0.1, shelf: 0.15, cabinet: 0.2, person: 0.15, plant: 0.15}
  # an item is placed just in front of glass (probability in [0, 1])
  near_glass_probability: 0.35
  # distance from the glass to an item in front of it, beyond the item's larger half extent
  near_glass_gap_m: [0.2, 1.0]
  # heading of an item in front of glass
  near_glass_yaw_deg: [-180.0, 180.0]
  # an item not in front of glass stands with its back to an edge of its floor, facing in, else
  # anywhere on it (shelves and cabinets always stand at an edge) (probability in [0, 1])
  wall_probability: 0.3
  # headings an item standing anywhere on its floor is turned to, one drawn uniformly (0: square to
  # the x and z walls)
  free_headings_deg: [0.0, 90.0, 180.0, 270.0]
  # turn in radians added to such an item's heading
  free_yaw_jitter_rad: [-0.2, 0.2]
  # width of a table
  table_width_m: [0.8, 2.0]
  # depth of a table
  table_depth_m: [0.6, 1.0]
  # height of a table's top
  table_height_m: [0.72, 0.76]
  # a table's top is wood, else plastic (probability in [0, 1])
  table_wood_probability: 0.6
  # width and depth of a chair's seat
  chair_width_m: [0.42, 0.5]
  # height of a chair's seat
  chair_seat_height_m: [0.43, 0.47]
  # height of a chair's back above its seat
  chair_back_height_m: [0.35, 0.5]
  # width of a bookcase
  shelf_width_m: [0.8, 1.6]
  # depth of a bookcase
  shelf_depth_m: [0.3, 0.45]
  # height of a bookcase (clipped to 0.3 m below the lowest ceiling)
  shelf_height_m: [1.2, 2.2]
  # a bookcase is wood, else plastic (probability in [0, 1])
  shelf_wood_probability: 0.5
  # books tried on one board of a bookcase (fewer when the board is full)
  shelf_books_per_board: [0, 8]
  # gap between a bookcase's side and the first book on a board
  shelf_first_book_inset_m: [0.0, 0.1]
  # gap between neighbouring books
  shelf_book_gap_m: [0.0, 0.02]
  # thickness of a book along its board
  book_width_m: [0.02, 0.06]
  # height of a book (a book taller than its compartment ends the board)
  book_height_m: [0.15, 0.3]
  # depth of a book (clipped to the bookcase's depth less 4 cm)
  book_depth_m: [0.12, 0.25]
  # width of a cabinet
  cabinet_width_m: [0.5, 1.2]
  # depth of a cabinet
  cabinet_depth_m: [0.4, 0.6]
  # height of a cabinet (clipped to 0.3 m below the lowest ceiling)
  cabinet_height_m: [0.7, 1.9]
  # a cabinet is plastic, else wood (probability in [0, 1])
  cabinet_plastic_probability: 0.6
  # height of a person
  person_height_m: [1.55, 1.9]
  # half a person's width across the shoulders
  person_half_width_m: [0.2, 0.25]
  # half a person's depth, chest to back
  person_half_depth_m: [0.1, 0.14]
  # brightness of a person's skin tone, as a fraction of the lightest
  person_skin_brightness: [0.25, 1.0]
  # width of a plant's square pot
  plant_pot_width_m: [0.25, 0.45]
  # height of a plant's pot
  plant_pot_height_m: [0.25, 0.45]
  # width of a plant's crown as a multiple of its pot's
  plant_crown_width_ratio: [1.2, 1.8]
  # height of a plant's crown (clipped so that the plant ends 0.3 m below the lowest ceiling)
  plant_crown_height_m: [0.4, 1.2]
  # width of a bench
  bench_width_m: [1.2, 2.0]
  # depth of a bench's seat
  bench_depth_m: [0.4, 0.6]
  # height of a bench's seat
  bench_seat_height_m: [0.42, 0.48]
  # side of a bin's square footprint
  bin_width_m: [0.35, 0.6]
  # height of a bin
  bin_height_m: [0.8, 1.1]
  # width of a car
  car_width_m: [1.7, 1.9]
  # length of a car
  car_length_m: [3.8, 4.8]
  # height of the top of a car's body (its cabin sits on it)
  car_body_height_m: [0.8, 1.0]
  # each channel of a car's paint colour (linear RGB)
  car_paint_color: [0.02, 0.7]
  # width of a crate
  crate_width_m: [0.35, 0.6]
  # depth of a crate
  crate_depth_m: [0.25, 0.5]
  # height of a crate
  crate_height_m: [1.4, 1.95]

# scenery behind outer glass
exterior:
  # ground and buildings outside (false: only the sky)
  enabled: true
  # height of the room's floor above the ground outside (upper storeys)
  ground_below_floor_m: [0.05, 12.0]
  # ground outside
  ground: {grass: 0.4, asphalt: 0.4, paving: 0.2}
  # buildings around the room
  buildings: [3, 12]
  # distance of a building from the room
  building_distance_m: [10.0, 60.0]
  # building height
  building_height_m: [6.0, 40.0]
  # trees (a trunk and a crown of boxes) outside
  trees: 0
  # distance of a tree from the building
  tree_distance_m: [4.0, 30.0]
  # tree height
  tree_height_m: [4.0, 12.0]
  # width of a building's face towards the site
  building_width_m: [8.0, 30.0]
  # depth of a building away from the site
  building_depth_m: [8.0, 20.0]
  # turn of a building away from facing the site, in radians
  building_turn_rad: [-0.3, 0.3]
  # side of a tree's square trunk
  tree_trunk_width_m: [0.2, 0.5]
  # height of a tree's trunk as a fraction of the tree's height
  tree_trunk_fraction: [0.35, 0.55]
  # width of a tree's crown as a fraction of the crown's height
  tree_crown_width_fraction: [0.5, 0.9]
  # distance between lamp posts along a street (builders with a street: shopfront; the same for the
  # other street_* and opposite_*)
  street_lamp_spacing_m: [12.0, 20.0]
  # height of a lamp post
  street_lamp_height_m: [4.5, 6.5]
  # height of a tree along the kerb (how many: trees)
  street_tree_height_m: [4.0, 8.0]
  # width of a building across the street
  opposite_building_width_m: [6.0, 15.0]
  # height of a building across the street
  opposite_building_height_m: [8.0, 25.0]
  # depth of a building across the street
  opposite_building_depth_m: [8.0, 14.0]

# camera effects on the RGB (labels untouched)
sensor:
  # apply sensor effects at all (false: the clean render, byte for byte)
  enabled: true
  # darken towards the image corners (cos^4 falloff of the lens)
  vignetting: true
  # fraction of light lost in the farthest image corner
  vignetting_strength: [0.05, 0.3]
  # Gaussian lens blur (defocus, lens softness)
  blur: true
  # a sample is blurred (probability in [0, 1])
  blur_probability: 0.3
  # blur standard deviation in pixels of the rendered image
  blur_sigma_px: [0.3, 1.0]
  # shot and read noise on the linear image
  noise: true
  # shot noise standard deviation at full scale (grows with the square root of the signal)
  shot_noise: [0.002, 0.01]
  # read noise standard deviation (the same at every signal level)
  read_noise: [0.0005, 0.003]
  # white-balance error: per-channel gains on the linear image
  white_balance: true
  # gain of the red channel
  gain_red: [0.92, 1.08]
  # gain of the green channel
  gain_green: 1.0
  # gain of the blue channel
  gain_blue: [0.92, 1.08]
  # JPEG compression artefacts (encode and decode with Pillow)
  jpeg: true
  # a sample is JPEG-compressed (probability in [0, 1])
  jpeg_probability: 0.3
  # JPEG quality
  jpeg_quality: [75, 95]

# ablation knobs: switch one randomisation off
randomize:
  # random materials and procedural textures (false: plain grey diffuse surfaces by role,
  # materials.NEUTRAL_GREYS)
  materials: true
  # random lighting and exposure (false: day, a clear sky of radiance 1, the sun of 5500 K at 45 deg
  # elevation from a fixed azimuth, lamps of 4000 K on in every lamp area (each upper-storey room of
  # a shopfront has one), exposure metered without jitter)
  lighting: true
  # scenery outside (false: no ground, buildings, trees or street furniture beyond the site itself,
  # and a constant sky)
  exterior: true
  # furniture, plants, people and street objects (false: none)
  distractors: true
  # random camera poses (false: config.fixed_camera: every range at its midpoint, aimed square on at
  # a pane's centre from the most probable height band)
  camera: true
