"""Integer codes shared by the kernels and the Python side.

Plain Python ints: kernels read them as compile-time constants, Python uses them
to fill and decode fields.
"""

# Robot state (field `state`).
SEARCHING = 0
APPROACHING = 1
HOMING = 2

# OPI-GA strategies (index into the behaviour PMF).
FORWARD = 0
CIRCULAR = 1
CORRELATED = 2
N_STRATEGIES = 3

# LAS phase.
LAS_TRAVEL = 0
LAS_DWELL = 1

# Event bits OR-ed into the per-robot `events` field between syncs.
EV_PICKUP = 1
EV_DROP = 2
EV_COLLISION = 4
EV_ENCOUNTER = 8
EV_ENERGY_OUT = 16
EV_STRATEGY_END = 32
EV_RUN_DONE = 64
EV_ARRIVED = 128

# Random streams: the table is opiga_ti.core.rng's (the kernels' and the Python side's).
from ..core.rng import (  # noqa: E402, F401
    S_AVOID,
    S_BLOCKED,
    S_CIRCLE_DIR,
    S_CRW,
    S_LAS_TARGET,
    S_LEVY_DIR,
    S_LEVY_LEN,
    S_RECOGNISE,
    S_RESAMPLE_ENERGY,
    S_RESAMPLE_FIND,
    S_RESAMPLE_WINDOW,
    S_SCAAM_TIE,
    S_SIGHTING,
    S_VIEWPOINT,
)

# Float parameters (field `fp`), index -> meaning. Filled by opiga_ti.sim.simulator.
FP_DT = 0  # s
FP_RADIUS = 1  # m
FP_SENSOR_RANGE = 2  # m, from the body surface
FP_AVOID_DIST = 3  # m, a reading under this triggers a turn
FP_COLLISION_DIST = 4  # m
FP_CAMERA_RANGE = 5  # m, centre to object
FP_CAMERA_COS = 6  # cos(half field of view)
FP_PICKUP_DIST = 7  # m, centre to object centre
FP_LED_RANGE = 8  # m, centre to centre
# 9, 10: free (once the single nest's centre; every nest is now in the `nest` field)
FP_NEST_R = 11
FP_CELL = 12  # m, obstacle grid cell
FP_CRW_AHEAD = 13  # probability of keeping the heading
FP_LEVY_MU = 14
FP_LEVY_MIN = 15  # m
FP_LEVY_MAX = 16  # m
FP_BOOST = 17  # OPI-GA multiplicative boost (1.2)
FP_PMF_STEP = 18  # OPI-GA end-of-strategy step (0.02)
FP_LAS_A = 19
FP_LAS_B = 20
FP_LAS_CELL = 21  # m
FP_SCAAM_CELL = 22  # m
FP_SCAAM_DECAY = 23  # factor per mark interval
FP_ALPHA_COLLECT = 24
FP_ALPHA_COLLISION = 25
FP_SIDE = 26  # m, arena side
FP_INV_CELL = 27  # 1 / FP_CELL
FP_CONTACT_RELEASE = 28  # m, a contact ends when the body gap exceeds this
FP_NAV_CELL_INV = 29  # 1 / homing-grid cell (m)
FP_RECT_BIN_INV = 30  # 1 / building-bin side (m), spatial worlds
FP_CLEAR_CAP = 31  # m, spatial clearance is exact up to this distance
FP_OBJ_BIN_INV = 32  # 1 / object-bin side (m), spatial worlds
FP_ROBOT_BIN_INV = 33  # 1 / robot-cell side (m), cell lists
FP_NAV_CELL = 34  # m, homing-grid cell
FP_CAMERA_SIN = 35  # sin(half field of view)
FP_PAIR_REACH = 36  # m, centre distance under which robots interact (rays or LED)
FP_RECOGNISE = 37  # probability per step that an object in reach is recognised (1: always)
FP_LEG_TOL = 38  # m, compass headings: a leg ends when less than this is left along it
FP_CAR_RADIUS = 39  # m
FP_CAR_STEP = 40  # m a car drives per step
FP_CAR_SPACING = 41  # m of lane kept between a car and the car ahead (centre to centre)
FP_CAR_BIN_INV = 42  # 1 / car-cell side (m), spatial worlds
FP_CAR_REACH = 43  # m, centre distance under which a robot's rays or body can touch a car
FP_RECOGNISE_SIGHTING = 44  # probability that a sighting (an object coming into view) is recognised
FP_RECOGNISE_VIEWPOINT = 45  # probability that an object in view from a new place is recognised
FP_VIEW_CELL_INV = (
    46  # 1 / side (m) of the cells that are one viewpoint (detection "per_viewpoint")
)
FP_CAND_INV = 47  # 1 / side (m) of the object-candidate cells, grid worlds (CAND_CELLS a side)
N_FP = 48
# Grid worlds: the arena is cut into CAND_CELLS x CAND_CELLS cells, each with the bit set
# of the objects a robot anywhere in it may reach (kernels/physics.py, the object scan).
CAND_CELLS = 32

# Integer parameters (field `ip`).
IP_WINDOW = 0  # steps per strategy duration
IP_CRW_EVERY = 1  # steps between CRW decisions
IP_AVOID_HOLD = 2  # steps steering stays suspended after an avoidance turn
IP_ENCOUNTERS_ON = 3  # 0 or 1
IP_LAS_CELLS = 4  # cells per side
IP_LAS_DWELL = 5  # steps
IP_LAS_TIMEOUT = 6  # steps
IP_SCAAM_CELLS = 7  # cells per side
IP_SCAAM_EVERY = 8  # steps between marks / decisions
IP_GRID_N = 9  # obstacle grid cells per side in use
IP_SCAAM_ON_ENTRY = 10  # 1: SCAAM also marks and decides on entering a cell
IP_SCAAM_PREFER_AHEAD = 11  # 1: SCAAM keeps its heading when the cell ahead ties
IP_NAV_N = 12  # homing-grid cells per side
IP_RECT_BINS = 13  # building bins per side
IP_OBJ_BINS = 14  # object bins per side
IP_ROBOT_BINS = 15  # robot cells per side
IP_COMPASS = 16  # 1: every heading is 0, 90, 180 or 270 degrees (robot.headings = "compass4")
IP_CARS = 17  # cars per trial
IP_CAR_BINS = 18  # car cells per side, spatial worlds
IP_DETECTION = 19  # DETECT_* below: how an object in view is recognised
IP_DWELL_STEPS = 20  # steps an object must stay in view to be recognised (detection "dwell")
IP_COLLISION_STOP = 21  # steps a robot stands still at each collision onset
IP_ENERGY_OUT = 22  # ENERGY_OUT_* below: OPI-GA's reaction when energy runs out
IP_ZERO_FIT = 23  # ZERO_FIT_* below: OPI-GA's collision term of the fitness
IP_WINDOW_CREDIT = 24  # CREDIT_* below: which strategy the +-step window update credits
IP_COLLISION_SENSE = 25  # COLLIDE_* below: what a collision is measured by
IP_VIEW_SHARED = 26  # 1: a viewpoint's outcome is the same for every robot (per_viewpoint)
N_IP = 27

# robot.detection
DETECT_PER_SECOND = 0
DETECT_PER_SIGHTING = 1
DETECT_DWELL = 2
DETECT_PER_VIEWPOINT = 3
# robot.collision_sensing: the body's gap to anything, or the proximity sensors' readings
COLLIDE_BODY = 0
COLLIDE_SENSORS = 1
# opiga.energy_out
ENERGY_OUT_RESET_RESAMPLE = 0
ENERGY_OUT_BOOST_ONCE = 1
ENERGY_OUT_BOOST_NO_RESAMPLE = 2
# opiga.zero_collision_fitness: a1 c_g + (0 | a2 / max(e_g, 1) | a2 / (1 + e_g))
ZERO_FIT_AS_PRINTED = 0
ZERO_FIT_AS_ONE = 1
ZERO_FIT_ONE_PLUS = 2
# opiga.window_credit: the strategy current at the tick, or the one that ran the window
CREDIT_AT_TICK = 0
CREDIT_RUNNING = 1

# Benchmark-only switches that compile a phase out (kernels take them as templates).
ABLATE_RAYS = 1  # no static-obstacle ray tracing
ABLATE_PAIRS = 2  # no robot-robot loop (rays, contact, encounters)
ABLATE_OBJECTS = 4  # no object scan (pickup, camera)
