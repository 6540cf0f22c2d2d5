# The virtual studio's scene (app/studio/scene.py reads it and documents every field):
# the room, the light, the actor's clothing, the cameras' sensor noise, and the timing
# of a motion program. Colours are "#RRGGBB" (sRGB, red first, as a person writes them;
# images come out BGR). Lengths in metres, times in seconds, world frame Z up.
room:
  size: [10.0, 10.0]        # floor extent along x and y, centred at the origin
  wall_height: 6.0          # no ceiling: the top camera hangs in an open truss
  floor: "#7d7f7c"          # floor base colour (mottled, with faint 1 m tape lines)
  floor_lines: "#6a6c69"    # the tape-line grid on the floor
  floor_tile: 1.0           # tape-line spacing
  wall: "#aab6bf"           # cool light grey-blue walls (contrast with skin and shirt)
  skirting: "#5c6166"       # a 15 cm skirting band along the bottom of each wall
  panel: 1.25               # wall panel width (faint vertical seams)
  grain: 0.05               # relative amplitude of the surfaces' mottled texture
  texture_seed: 7           # the room's look; a take's seed does not change it
  sky: "#26282b"            # clear colour beyond the walls (never in view of the rig)
light:
  direction: [-0.30, -0.50, -0.81]  # travel direction of the directional light (down,
                                    # from above-front-right, so the shadow falls behind)
  ambient: 0.55             # fraction of albedo lit everywhere (the shadow's brightness)
  diffuse: 0.55             # directional term, times max(0, n . -direction)
  shadow_map: 1024          # texels a side of the one shadow map shared by every view
  shadow_extent: 1.4        # half-size of the square around the actor that casts shadows
actor:
  shirt: "#c23b22"
  trousers: "#1f3a7a"
  skin: "#d9a07c"
  hair: "#3a281c"
  shoes: "#1e9e5a"          # coloured, not white: a white shoe in shade is floor grey
noise:
  sigma: 2.0                # Gaussian sensor noise, grey levels, per pixel and channel
  gain: 0.02                # per-frame, per-camera gain uniform in [1 - gain, 1 + gain]
motion:
  initial_hold: 1.0         # seconds in the initial pose before the first clip
  blend: 0.5                # shortest cross-fade between two clips
  turn_rate: 220.0          # deg/s: a blend that turns the actor lasts >= turn / turn_rate
  move_rate: 1.2            # m/s: a blend that moves the actor lasts >= distance / move_rate
  loop_seconds: 4.0         # a looping clip plays whole cycles for at least this long
  max_radius: 0.7           # clips are centred; the root stays within this of the origin
                            # (nearer the arc, the side cameras lose the feet)
render:
  margin: 3                 # extra pixels rendered around what the distortion needs
