"""The contract between the model and the integrators: where each scalar lives in the flat vectors.

The kernels see only flat numpy arrays and scalars. Constant scalars travel in one float64 vector
``p`` whose layout is given by the ``P_*`` indices; the mutable scalars of the state (step count,
tether payout and its rate, burn time, deepest penetration) travel in ``st`` (``S_*``). Point bodies are laid out
as ``[net nodes | 4 MUs | chaser | tether masses]`` (the last only for the discretised tether: the
masses still on the drum wait there, their weight counted in the chaser's). Both
:mod:`ocnet.model.system` (which fills them) and :mod:`ocnet.sim` (which integrates them) import this
module and nothing else of each other.
"""

from __future__ import annotations

# ---------------------------------------------------------------- constant parameters, p[P_*]
P_DT = 0
P_N_NET = 1  # number of net nodes; MUs follow, then the chaser
P_CENTRE = 2  # centre node index (tether end)
P_CHASER = 3  # chaser body index
P_TETHER_EA = 4  # N
P_TETHER_ZETA = 5
P_WINCH_OFFSET_Z = 6  # winch attachment, chaser-relative Z (m)
P_TARGET_MASS = 7
P_TARGET_RADIUS = 8
P_TARGET_HALF_LENGTH = 9
P_CONTACT_OMEGA = 10
P_CONTACT_ZETA = 11
P_MU_FRICTION = 12
P_SLIP_SPEED = 13
P_THRUST = 14  # N: the largest thrust magnitude per MU (F)
P_PROP_RATE = 15  # kg/s per MU at full thrust F
P_M0 = 16  # dynamic mass of an MU at ignition (wet mass + half its corner thread)
P_M_DRY = 17  # the same at the dry mass: the floor of the dynamic mass
P_CLOSE_FORCE = 18
P_LOCK_DIST = 19
P_LOCK_EA = 20  # axial stiffness x area of a locked closing link
P_LOCK_ZETA = 21
P_CLOSING_DIST = 22
P_MAX_SPEED = 23
P_TARGET_BOUND = 24  # bounding-sphere radius of the target for the broad phase (m)
P_MAX_RADIUS = 25  # largest contact radius of any body
P_CLOSEST_MARGIN = 26  # a burn also ends once the com-target distance exceeds its minimum by this (m); 0: off
P_LINE_DENSITY = 27  # kg/m of the paid-out tether moving at the payout rate; 0 with P_WINCH_INERTIA 0: massless
P_WINCH_INERTIA = 28  # the winch drum's rotational inertia over its radius squared, I/r² (kg)
P_SEG_LEN = 29  # discretised tether: rest length of one segment (m); 0: no lumped tether
P_SEG_K = 30  # its stiffness EA/l (N/m)
P_SEG_C0 = 31  # damping of the segment on the net's centre node (N s/m)
P_SEG_C = 32  # damping of a segment between two tether masses (N s/m)
P_BRAKE_TENSION = 33  # the locked winch's brake pays out above this line tension (N); inf: the paper's hard lock
P_SIZE = 34

# ---------------------------------------------------------------- mutable scalars, st[S_*]
S_STEP = 0  # integer step count since t = 0 (stored as float)
S_PAYOUT = 1  # paid-out tether rest length (m)
S_BURN = 2  # time the thrusters have been on (s)
S_MAX_PEN = 3  # deepest contact penetration so far (m)
S_MU_BURN = 4  # S_MU_BURN + k: MU k's full-thrust-equivalent burn time, ∫|f_k|/F dt (s)
S_MIN_DIST = 8  # the burn's closest com-target distance so far (m)
S_PAYOUT_RATE = 9  # the unlocked winch's payout rate (m/s): the speed of the paid-out line and the drum's rim
S_TETHER_N = 10  # discretised tether: lumped masses paid out so far (bodies chaser + 1 …)
S_SPOOL = 11  # discretised tether: rest length between the winch and the last paid-out body (m)
S_BRAKE_WORK = 12  # energy the winch's brake has dissipated: its tension times the length it paid out (J)
S_SIZE = 13

# ---------------------------------------------------------------- kernel return codes
RUNNING = 0
CLOSING_DISTANCE_REACHED = 1
DIVERGED = 2
CLOSEST_APPROACH_PASSED = 3

DIVERGENCE_CHECK_EVERY = 50
"""Steps between two divergence checks, counted from t = 0 (so chunking never moves a check)."""
