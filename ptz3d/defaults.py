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

# --- metrics -----------------------------------------------------------------
TARGET_SUCCESS = 0.9               # a target succeeds when >= 90 % of its disk is covered
RHO_WEIGHTS = (1.0, 1.0, 1.0)      # alpha_1..3 of the objective rho (2026 eq. 5)

# --- resource budgets (checked before a job starts, DESIGN.md section 7) -------
RAY_CHUNK = 1 << 20                # most rays cast in one Open3D call (24 MiB of float32 rays)
VISIBILITY_CACHE_BYTES = 512 << 20  # line-of-sight cache of a site, all camera positions together
MEMORY_BUDGET_BYTES = 8 << 30      # a site (grid, quality maps, cache) must fit in this
BYTES_PER_CELL = 200               # what a site holds per grid cell (grid arrays, quality maps, heightmap rays)
BYTES_PER_FACE = 200               # what a site holds per mesh triangle (trimesh + Embree)

# --- tolerances --------------------------------------------------------------
# A ray to a sample counts as unblocked when the first hit lies no nearer than
# this to the sample (metres): a mesh ground under the sample must not hide it.
LOS_EPS = 1e-2
# Relative slack of the inclusive frustum and range tests, so that a sample
# lying exactly on a border (in exact arithmetic) is not lost to rounding.
BORDER_RTOL = 1e-9
