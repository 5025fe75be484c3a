"""The kernel state's type and the packing of its arrays (column and entry names).

What each field and column means is documented in :mod:`harvestplan.sim.state`, which
re-exports every name here; code outside ``harvestplan.sim`` reads the state through that
module's accessors, never through these columns.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

# robot parameter vector rp
RP_VX, RP_VY, RP_VZ, RP_AX, RP_AY, RP_AZ, RP_DX, RP_DZ, RP_TGRASP, RP_TPLACE = range(10)
# continuous platform motion only (rp longer than 10): platform speed, then each arm's x range
RP_VPLAT, RP_ARM_X0 = 10, 11
# arm_f columns
AF_X, AF_MOVE_OK, AF_AVAIL, AF_X_PREV = range(4)
# grp_f columns
GF_Z, GF_HELD, GF_MOTION_END, GF_FREE, GF_Z_PREV, GF_Z_LO, GF_Z_HI, GF_OLD_END = range(8)
# grp_i columns
GI_FRUIT, GI_ARM, GI_DONE = range(3)
# fruit_i columns
FI_STATUS, FI_ATTEMPTS, FI_INFLIGHT = range(3)
# misc entries
MI_MAKESPAN, MI_STEPS, MI_COMMITS = range(3)

EPS = 1e-9  # time tolerance of every comparison in the simulator (s)


class KernelState(NamedTuple):
    """Static scene and robot arrays plus the dynamic state (see the module docstring)."""

    rp: np.ndarray
    pos: np.ndarray
    need: np.ndarray
    drop: np.ndarray
    appear: np.ndarray
    reach: np.ndarray
    grp_off: np.ndarray
    arm_group: np.ndarray
    arm_f: np.ndarray
    grp_f: np.ndarray
    grp_i: np.ndarray
    fruit_i: np.ndarray
    misc: np.ndarray
