# The foraging world with another grip limit: the gripper takes objects up to 180 mm (the
# shipped world: 250 mm); everything else is configs/world/foraging.yaml's. Conditions learned
# in the shipped world say pick succeeds up to ~250 mm here too: reuse-grip.yaml measures how
# many task experiences the splits need to correct that, against re-learning the conditions.
# The paper's foraging world (section 4): enough objects, and a camera that sees the whole arena,
# so that `find` always succeeds; object sizes spread around the 250 mm grip limit so that both
# large (unpickable) and small objects are common. Units: mm, rad, s. Mirrors afford.worlds.foraging.config.WorldConfig; episode rules
# (length, start holding) are the task's: configs/tasks/explore.yaml.
kind: foraging                 # world kind (afford.worlds registry)
name: foraging-grip            # label written into run folders and logs

physics:
  dt: 0.02                     # physics time step, s (pymunk steps at 50 Hz)
  control_rate: 10.0           # controller rate, Hz: sensors read and commands set every 0.1 s

arena:
  width: 3000.0                # arena width, mm (x from 0 to width, walls on all four sides)
  height: 3000.0               # arena height, mm

robot:
  radius: 150.0                # robot body radius, mm; the gripper point is at the front edge
  max_speed: 400.0             # linear speed limit v, mm/s (differential drive)
  max_turn_rate: 1.5           # angular speed limit w, rad/s (a full turn takes ~4.2 s)

camera:
  fov: 1.0472                  # full field of view, rad (60 degrees)
  range: 4500.0                # max centre-to-centre distance at which objects are seen, mm (> arena diagonal)
  noise_distance: 0.0          # std dev of reported distance, mm (0 = noise off, the default)
  noise_size: 0.0              # std dev of reported size, mm
  noise_bearing: 0.0           # std dev of reported bearing, rad

sonar:
  count: 8                     # beams in the sonar ring, evenly spaced, first beam straight ahead
  range: 3000.0                # max sonar range from the robot's surface, mm

gripper:
  max_size: 180.0              # objects larger than this cannot be picked, mm: 180, not the shipped 250 (configs/experiments/reuse-grip.yaml)
  reach: 500.0                 # objects farther than this (gripper point to surface) cannot be picked, mm (paper: distance <= 500)

actions:
  drive: tick                 # tick: pymunk driven body, command set once per tick (~1.8x faster simulate; goto detours when wedged, Table 1 reproduces from 5000 experiences) | per_step: velocity set every physics step (the earlier drive: reproduces earlier runs byte for byte); docs/foraging.md "Motion"
  goto_stop_distance: 250.0    # goto stops when the target is this close (gripper to surface), mm; < reach so pick can follow
  find_timeout: 8.0            # find gives up after this long, s (a full turn takes 2*pi/max_turn_rate)
  find_sweep: ccw              # ccw: always counter-clockwise, each find continues the last sweep | random: direction drawn per find. ccw measured better (bench/find_sweep.py, 8 seeds x 300 exps: expert 0.843 vs 0.778, acquired 0.809 vs 0.751); docs/foraging.md
  goto_timeout: 15.0           # goto gives up after this long, s
  pick_duration: 1.0           # time the grasp takes, s
  drop_duration: 1.0           # time putting an object down takes, s

objects:
  count: 12                    # objects placed at random in the arena each episode (validation rejects more than the arena places reliably)
  size_min: 100.0              # smallest object, mm (diameter of a circle, side of a square/triangle)
  size_max: 400.0              # largest object, mm: uniform sizes, half of them above the 250 mm grip limit
  colors: [red, green, blue, yellow]   # colours drawn uniformly
  shapes: [circle, square, triangle]   # shapes drawn uniformly
  min_gap: 100.0               # minimum free space between placed bodies and walls, mm
