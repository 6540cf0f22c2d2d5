# kickcap physics: every tunable of the PyBullet world in one place (physics/config.py
# reads it and documents each field; docs/design.md section 7). World frame: metres, seconds,
# Z up; the capture studio's person stands at the origin facing +Y, the goal is in +Y.

time:
  physics_hz: 240          # fixed physics steps per second
  frame_fps: 15            # pose frames per second; physics_hz / frame_fps must be an
                           # integer (16 substeps per frame), checked when this file loads

gravity: [0.0, 0.0, -9.81]

solver:
  iterations: 50
  # Contacts are created only within 1 mm and every penetration is resolved by split
  # impulse, so no position correction turns into velocity: a bounce then keeps exactly
  # the combined restitution whatever the step phase (Bullet's defaults, 20 mm and
  # Baumgarte correction, scatter a 2 m drop's rebound between 0.48 and 0.67 of the
  # impact speed).
  contact_breaking_threshold: 0.001
  split_impulse: true
  # Bullet finds a contact only at the end of a step, so a 20 m/s foot is up to 8 cm
  # into the ball when it does, and an off-centre strike solved that deep leaves along
  # the overlap's normal, not the first touch's (it lost up to a quarter of its speed,
  # more the faster the foot). A physics step in which a colliding bone may reach the
  # ball is split into pybullet steps in which neither moves more than this (m); the
  # hooks still see one step (physics/avatar.py Avatar.splits).
  contact_travel: 0.005
  # Bones collide with the ball alone, so a bone that cannot reach it in a frame (its
  # whole sweep farther from the ball than the ball can come, even if another bone
  # kicks it) is not driven: it sleeps and is placed on its pose at the frame's end
  # (physics/avatar.py). A step with no bone driven and the ball at rest on the ground,
  # slower than skip_rest_speed (m/s), is not run at all: the clock and the hooks go
  # on, the ball stays (physics/world.py). A resting ball in pybullet creeps at most
  # ~3e-5 m/s; 0.001 lets it settle first. false: every bone driven, every step run
  # (the reference; replays agree with it to well under a millimetre).
  dormant_bones: true
  skip_rest_speed: 0.001

ball:                      # FIFA size 5
  radius: 0.11
  mass: 0.43
  shell_inertia: true      # inertia of a thin shell (2/3 m r^2), not a solid sphere
  # Restitutions multiply (Bullet). The ball's own 0.84 is FIFA's steel-plate test
  # (dropped from 2 m, rebounds 120-165 cm: e = sqrt(1.41 / 2) = 0.84).
  restitution: 0.84
  friction: 0.6            # sliding friction ball-on-grass (multiplied by pitch.friction)
  # Rolling resistance arm (m): torque = value x normal force (Bullet's rollingFriction,
  # multiplied by pitch.friction). 0.017 m rolls a ball released at 3.43 m/s (a FIFA
  # ball-roll ramp, 1 m high) about 6 m, the middle of FIFA's 4-8 m for good turf; that
  # is a mean deceleration of ~0.9 m/s^2 (a/g ~ 0.09, in natural grass's 0.05-0.1).
  rolling_friction: 0.017
  spinning_friction: 0.005 # m, the same for spin about the contact normal
  drag_coefficient: 0.25   # air drag Cd (a football above ~10 m/s, post drag crisis)
  lift_slope: 1.0          # Magnus lift C_L = lift_slope * r|w|/|v|, at most max_lift
  max_lift: 0.3
  air_density: 1.2         # kg/m^3
  spin_damping: 0.05       # Bullet angularDamping (fraction of spin lost per second)
  rest: [0.12, 0.30]       # default resting point (x, y): where the right toe of the
                           # DeepMimic kick clip sweeps forward lowest and fastest, relative
                           # to where the clip starts (0.1-0.45 m ahead, 0.1-0.14 m to the
                           # right, toe 0.1-0.25 m up). That clip is a high front kick: as
                           # the studio performs it (stepping back first) it only brushes a
                           # ball here; the synthetic instep kick of the tests aims here.
  ccd: true                # swept-sphere CCD so a 40 m/s ball cannot pass a post or net

pitch:
  # Ball on grass: 0.84 x 0.73 = 0.61, so a 2 m drop rebounds 0.75 m (FIFA's range for
  # a ball on turf is 0.6-1.0 m).
  restitution: 0.73
  friction: 1.0
  touchline_x: 34.0        # |x| of the touchlines (a 68 m wide pitch)
  halfway_y: -41.5         # the halfway line (the goal line is 52.5 m away)

goal:                      # regulation goal, centred on x = 0
  line_y: 11.0             # the goal line: a penalty's distance from the studio centre
  width: 7.32              # between the posts' inner edges
  height: 2.44             # ground to the crossbar's lower edge
  post_radius: 0.06        # posts and crossbar are 0.12 m thick, as the goal line is wide
  post_restitution: 0.9
  net_depth: 2.0           # the net is a box 2 m deep behind the goal line
  net_restitution: 0.1     # a net stops the ball: most of its speed is lost
  net_friction: 0.9
  net_thickness: 0.3       # collision slabs behind the net's surface (no tunnelling)

avatar:
  bone_mass: 100.0         # kg: heavy and driven by velocity every substep, so a bone
                           # follows its pose and a contact passes on its momentum
  # The pose is followed exactly (the ball cannot slow the foot), so the foot's
  # effective mass and the foot-ball coefficient of restitution fold into one number:
  # exit / foot speed = 1 + 0.84 x 0.34 = 1.29, inside the 1.2-1.35 measured for instep
  # kicks (Lees & Nolan 1998; Asai et al. 2002).
  restitution: 0.34
  friction: 0.5
  # A bone needing more than this between two frames is a tracking glitch: its
  # collisions are off for that frame instead of it being flung at the ball. 30 m/s
  # is above any real foot (elite kicks reach ~25 m/s) and moves a bone 0.125 m a
  # step, less than the thinnest bone plus the ball (0.145 m), so nothing tunnels.
  max_bone_speed: 30.0
  max_correction_speed: 2.0   # m/s: how fast a bone pushed off its pose returns to it
  clearance: 0.01          # m: a bone re-enabled closer than this to the ball waits
  ankle_from_heel: 0.25    # the ankle joint is this fraction of the foot in front of the heel
  radius:                  # capsule radii, metres
    head: 0.10
    torso: 0.13
    upper_arm: 0.045
    forearm: 0.04
    thigh: 0.07
    shank: 0.055
    foot: 0.045

events:
  kick_min_dv: 1.0         # m/s: a bone contact that changes the ball's velocity by less
                           # is a touch, not a kick
  kick_min_foot_speed: 1.0 # m/s at the contact point: a ball bouncing off a still leg
                           # is not a kick
  kick_max_contact_s: 0.05 # a contact lasting longer is closed as a kick at this age
  rest_speed: 0.05         # m/s: the ball is at rest below this ...
  rest_time_s: 0.25        # ... for this long, on the ground
  airborne_height: 0.02    # m above resting height: the ball is in the air

reset:                     # where the ball goes back to ball.rest (or the --ball point)
  after_goal_s: 2.0
  after_out_s: 1.0
  after_rest_s: 4.0        # at rest out of the person's reach for this long (0: never)
  reach: 2.5               # m from the resting point
