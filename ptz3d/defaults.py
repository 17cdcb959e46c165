"""Defaults and tolerances, in one documented place.

Every module that needs one of these numbers imports it from here, so that a
change of protocol or of the coverage model is one edit. Units are stated on
each line; angles are degrees here because these are the values a user types
into a scene file or on the command line (the code converts at the edge).
"""

# --- the camera (the papers' simulation protocol, 2026 paper Table 1) -------
HFOV_DEG = 60.0                    # horizontal field of view at zoom 1
RESOLUTION = (1280, 960)           # (width, height) pixels, 4:3
ZOOM_RANGE = (1.0, 20.0)           # optical zoom factor L in [L_min, L_max]
TILT_RANGE_DEG = (0.0, 90.0)       # depression below the horizon, 90 = nadir
# How fast a camera moves between presets (a tour's moves): a mid-range PTZ dome's preset speeds
# (datasheets give 100-400 deg/s pan, 60-200 deg/s tilt, 3-6 s through the zoom range). A move
# takes the time of its slowest axis (ptz3d.camera.move_time).
PAN_SPEED_DEG_S = 120.0            # degrees per second of pan
TILT_SPEED_DEG_S = 90.0            # degrees per second of tilt
ZOOM_TIME_S = 4.0                  # seconds from one end of the zoom range to the other
CAMERA_HEIGHT = 10.0               # metres, protocol mounting height
PAN_DEG = 0.0                      # default pan (azimuth from +x, CCW)
TILT_DEG = 90.0                    # default tilt (nadir)
ZOOM = 1.0                         # default zoom

# --- the coverage model (DESIGN.md section 3) -------------------------------
# A sample is covered when it projects inside the image, is in line of sight,
# and is imaged with at least RHO_MIN pixels per metre (EN 62676-4
# "detection"); this bounds the footprint by R(L) = f_px(L) / RHO_MIN.
RHO_MIN = 25.0                     # px/m
# Working distance D of the resolution quality: density RHO_WORK
# (EN 62676-4 "observation").
RHO_WORK = 62.5                    # px/m
# EN 62676-4's DORI levels, px/m, lowest first: what a requirement's level names (ptz3d.requirements).
DORI_LEVELS = {"detect": 25.0, "observe": 62.5, "recognise": 125.0, "identify": 250.0}
# Requirement zones shown each with its name (a label, a legend entry) up to this many; past it (a city's
# crossings and footways from OSM are hundreds) the map and the web view draw them together, the tables name them.
MAX_NAMED_ZONES = 24

# --- mesh scenes ----------------------------------------------------------------
OBSTACLE_HEIGHT = 0.5              # metres above the terrain that make a cell an obstacle
GROUND_WINDOW = 60.0               # metres, square of the grey opening that finds the terrain

# --- quality maps (DESIGN.md section 4) -------------------------------------
QSB_SIGMA = 2.0                    # metres, Gaussian smoothing of Q_sb (eq. 8-10)
QSB_TRUNCATE = 3.0                 # kernel radius R = QSB_TRUNCATE * sigma
ALPHA_SB = 1.0                     # weight of the layout term in Q_s (eq. 12)
ALPHA_ST = 1.0                     # weight of the target term in Q_s (eq. 12)
SPM_SIGMA = 2.0                    # metres, low-pass of the ICME potential map (eq. 2)

# --- pedestrians (2026 paper section 3.1.3, DESIGN.md section 4) ----------------
PEDESTRIAN_HEIGHT = 1.8            # metres
PEDESTRIAN_WIDTH = 0.4             # metres, shoulder width
PEDESTRIAN_SPEED = 0.5             # m/s along a path
K_PR = 10.0                        # steepness of Q_pr (eq. 19)
RHO_0 = 0.5                        # occupancy at Q_pr's midpoint (eq. 19)
K_PV = 10.0                        # steepness of Q_pv (eq. 22)
D_0 = 0.8                          # centre distance / half diagonal at Q_pv's midpoint (eq. 22)
ALPHA_PR = 0.5                     # weight of Q_pr in Q_p (eq. 23); the paper gives none
ALPHA_PV = 0.5                     # weight of Q_pv in Q_p (eq. 23)
EPS_P = 0.6                        # Q_p above which a pedestrian is well seen: its camera holds (Algorithm 2's eps_p)

# --- metrics -----------------------------------------------------------------
TARGET_SUCCESS = 0.9               # a target succeeds when >= 90 % of its disk is covered
RHO_WEIGHTS = (1.0, 1.0, 1.0)      # alpha_1..3 of the objective rho (2026 eq. 5)

# --- resource budgets (ptz3d.budget, checked before a job starts, DESIGN.md section 7) ---
# Measured with /usr/bin/time -v as docs/budget.md shows; each estimate is an upper bound of the peak RSS.
# The budget: this project's reference machine has 24 GB (23.5 GiB). 16 GiB leaves 7.5 GiB for the
# OS, the desktop, the page cache and another program, and a margin for what the estimates miss.
# `ptz3d --max-memory 32G` or PTZ3D_MAX_MEMORY=32G sets it for another machine.
MEMORY_BUDGET_BYTES = 16 << 30     # bytes a job may take
BASE_BYTES = 384 << 20             # bytes, the interpreter with numpy, scipy, trimesh, Open3D and matplotlib loaded
RAY_CHUNK = 1 << 20                # most rays cast in one Open3D call (24 MiB of float32 rays)
VISIBILITY_CACHE_BYTES = 512 << 20  # line-of-sight cache of a site, all camera positions together
BYTES_PER_CELL = 160               # bytes a job holds per grid cell (grid arrays, quality maps, heightmap rays, potentials)
BYTES_PER_WINDOW_CELL = 200        # bytes per window cell in one pass of the batched coverage (its points, projections, masks)
COVERAGE_BATCH_CELLS = 1 << 18     # most footprint-window cells one pass of the batched coverage holds (ptz3d.coverage)
BYTES_PER_FACE = 200               # bytes a site holds per mesh triangle (trimesh + Embree)
# Cameras: each is a scene-file table, a PTZCamera and its footprint arrays (9 KiB measured at 5,000 cameras);
# an evaluation costs each about SECONDS_PER_CAMERA (0.2-0.4 ms measured). 50,000 cameras are 50 times the
# 1 km^2 scale benchmark, about 25 s per evaluation and 20 minutes for a 50-iteration solve.
BYTES_PER_CAMERA = 16 << 10        # bytes per camera
SECONDS_PER_CAMERA = 5e-4          # seconds per camera per evaluation (2 cores)
MAX_CAMERAS = 50_000               # cameras in one scene
# Rays: the first evaluation casts each camera's cells within its range R(L) at the current zoom.
RAYS_PER_SECOND = 5e6              # Open3D line-of-sight rays per second on 2 cores
MAX_RAYS = 1_000_000_000           # rays of one evaluation (over 3 minutes of casting)
# Pixels: rendered views hold colour (and depth, labels) until written; the GL framebuffer one view at a time.
RENDER_MAX_SIDE = 16384            # pixels, GL_MAX_RENDERBUFFER_SIZE of Mesa's llvmpipe and OSMesa (most GPUs too)
COLOR_BYTES_PER_PIXEL = 8          # bytes: RGB uint8, and its PNG encoding
DEPTH_BYTES_PER_PIXEL = 8          # bytes: float32 depth, and its copy as written
SEGMENTATION_BYTES_PER_PIXEL = 8   # bytes: label image and its colours
FRAMEBUFFER_BYTES_PER_PIXEL = 32   # bytes: RGBA8 + depth renderbuffers, pyrender's read-back colour and float depth
CUBE_FACE_OVERSIZE = 1.1           # a panorama's cube faces are about width / pi * this pixels a side
PANORAMA_BYTES_PER_PIXEL = 32      # bytes per rendered panorama pixel: six faces, their float blend, the PNG (20 measured)
PANORAMA_INPUT_BYTES_PER_PIXEL = 8  # bytes per pixel of a read panorama: decoded RGB and its gathering layout
EXTRACT_BYTES_PER_PIXEL = 20       # bytes per extracted pixel: float32 map_x, map_y, the view, its PNG (14 measured)
# Tracking: steps are held as records until written to steps.jsonl, frames until animation.gif is written.
MAX_TRACK_STEPS = 1_000_000        # steps of one run (about a day at dt = 0.1 s)
TRACK_STEP_BYTES = 2 << 10         # bytes per step: its record and the history of every camera's pose
TRACK_RECORD_BYTES = 1 << 10       # bytes per camera and pedestrian of a step record
ANIMATION_FRAME_BYTES = 2 << 20    # bytes per animation frame: a 960 x 416 RGB image and its GIF palette copy

# --- draft scenes (``ptz3d scene init``) ---------------------------------------
DRAFT_EXTENT = (5.0, 10_000.0)     # metres, the span of a plausible scene mesh; outside it the units are guessed
DRAFT_MAX_HEIGHT = 1000.0          # metres, the tallest plausible scene mesh (the tallest tower is 828 m)
DRAFT_INTERVALS = (0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0)  # metres, sampling steps a draft picks from
DRAFT_MAX_SAMPLES = 200_000        # ground samples a draft aims below: a solve in minutes, not hours
POLE_HEIGHT = 6.0                  # metres above the ground of a suggested camera mount (a street-light pole)
POLE_CLEARANCE = 2.0               # metres, least distance from a suggested mount to a building or the ROI border
POLE_REACH = 30.0                  # metres, farthest a suggested mount stands from a building (a street, a square)
POLE_AREA = 900.0                  # square metres of open ground per suggested camera (about 30 m x 30 m)
DRAFT_MAX_CAMERAS = 12             # most cameras a draft suggests (--cameras asks for more)
DRAFT_TILT_DEG = 30.0              # tilt of a suggested camera, degrees below the horizon
# Candidate mounts of ``ptz3d plan`` (ptz3d.mounts.auto_mounts): denser than a draft's cameras, so that
# the plan has a choice at every corner and along every block.
PLAN_POLE_AREA = POLE_AREA / 4     # 225 m2 of open ground per candidate pole at most: four per draft camera
# metres, the least distance between two automatic candidates of one kind (poles; wall brackets facing the same way;
# roof edges): about half the 44 m range of the default camera at zoom 1 (RHO_MIN), so a neighbour sees much the
# same; on Etoile (854 m x 676 m at 2 m) it gives about 1,500 candidates, 15 m over 3,000 (past PLAN_MAX_AUTO_MOUNTS).
PLAN_MOUNT_SPACING = 25.0
WALL_MOUNT_HEIGHT = 5.0            # metres above the ground of a wall bracket: typical, over a shop front, out of reach
WALL_ROOF_MARGIN = 0.5             # metres a wall bracket stays under its roof (a lower facade gets it lower)
MOUNT_MIN_HEIGHT = 2.5             # metres above the ground, the lowest automatic bracket: out of a passer-by's reach
ROOF_MOUNT_OFFSET = 1.0            # metres above the roof of a roof-edge bracket (on the parapet, clear of the roof)
PLAN_MAX_AUTO_MOUNTS = 2000        # most automatic candidates of a plan: its pose grid stays in memory and minutes
# The pose grid of a plan's candidates. A mount's worth is mostly its long sightlines, which only a
# zoomed pose low on the horizon reaches: on Etoile the best 10 of 150 mounts at the grid's poses score
# 0.023 with zoom 1 and tilts 10-90, 0.19 with these zooms and tilts (docs/results/placement).
PLAN_ZOOMS = (1.0, 2.0, 4.0, 8.0)
PLAN_TILTS_DEG = (2.0, 4.0, 7.0, 12.0, 20.0, 35.0, 60.0, 90.0)
# A plan's (candidate, pose, sample) triples: about 110 bytes each at the peak of building them. Past this
# many (measured on a sample of candidates), the plan chooses on a coarser grid of the same scene
# (interval doubled, up to PLAN_MAX_COARSENING times), and the chosen cameras' pointing is refined and
# scored on the scene's own grid.
PLAN_MAX_NONZEROS = 25_000_000
PLAN_MAX_COARSENING = 3
PLAN_SAMPLE_CANDIDATES = 40         # candidates measured to estimate the triples of all
PLAN_BYTES_PER_TRIPLE = 110         # bytes per triple at the peak: footprints, the incidence and its parts (docs/budget.md)

# --- untrusted input (scene files, poses files, results: DESIGN.md section 6) ---
# Names that become file names (cameras, pedestrians, poses) are at most this
# many characters: far below every file system's 255, leaving room for suffixes
# such as ".seg.color.png", and short enough to read in a table.
MAX_NAME_LENGTH = 64
# Largest scene file read, bytes: MAX_CAMERAS cameras, as write_scene writes
# them, take 9.8 MiB; a file past this is refused before it is parsed (parsing
# a 30 MiB TOML alone takes 15 s and a few GiB).
MAX_SCENE_FILE_BYTES = 16 << 20
# `ptz3d scene check` lists at most this many errors of one file; past it, the
# rest are likely consequences of one mistake repeated (a units slip, a copy-paste).
MAX_SCENE_ERRORS = 20
# Highest camera mount, metres above the scene's z = 0 (the ground): above the
# tallest building (828 m); higher is an aircraft's view, not a PTZ mount, and
# usually a unit slip (millimetres).
MAX_CAMERA_HEIGHT = 1000.0
# Largest optical zoom factor of a zoom_range: PTZ lenses reach about 40x. The
# footprint range R(L) = f_px(L) / RHO_MIN grows with L (about 44 km at 1000x
# for 1280 px at 60 degrees), so a 1e9 zoom makes every range test meaningless.
MAX_ZOOM = 1000.0
# A mesh "looks like the wrong units" when, after `units`, an obstacle stands
# taller than MESH_MAX_HEIGHT metres above the ground (a building in centimetres
# read as metres), or its horizontal extent exceeds MESH_ROI_RATIO times the
# ROI's larger side. Such messages then carry a units hint.
MESH_MAX_HEIGHT = 1000.0           # metres
MESH_ROI_RATIO = 100.0             # mesh extent / ROI side, horizontal

# --- tolerances --------------------------------------------------------------
# A ray to a sample counts as unblocked when the first hit lies no nearer than
# this to the sample (metres): a mesh ground under the sample must not hide it.
LOS_EPS = 1e-2
# Relative slack of the inclusive frustum and range tests, so that a sample
# lying exactly on a border (in exact arithmetic) is not lost to rounding.
BORDER_RTOL = 1e-9
