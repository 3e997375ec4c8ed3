"""The gait table of the bio-inspired gait scheduler, as data.

Each gait is a period T [s], a duty factor d (the fraction of the cycle a leg is in stance) and a
phase offset theta_i per leg in the order FL, FR, RL, RR (paper, Supplementary Section 5:
phi_i = phi_1 + theta_i, leg i in stance while phi_i < d). Ids follow the paper's order
(Gamma* in [0, 7]) and equal the constants of ``lta_msgs/GaitCommand``; a test checks that.

Which table: the one in the authors' published deployment code (DESIGN section 7), not the
paper's Supplementary Table 2. The code is what their policies ran with, and it has a stand gait,
which the paper's table leaves out though pi_G selects it. Where the two disagree:

- amble: duty 0.625 in the code, 0.55 in Table S2.
- bound: offsets .5/.5/0/0 in the code, 0/0/.5/.5 in Table S2. The same pattern (front pair
  and rear pair half a cycle apart); only which pair starts the cycle differs.
- limp (Table S2's "Unnatural"): offsets .5/.5/.5/0 in the code, .05/.5/.5/0 in Table S2. The
  paper's .05 makes FL and RR almost a trot pair, so we read it as a typo; the code's
  three-legs-against-one pattern is the deliberately unnatural gait.
- stand (period 1.0, duty 1.0, all offsets 0): only in the code.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Gait:
    name: str
    period: float                                   # T [s]
    duty: float                                     # d [-], stance fraction of the cycle
    offsets: tuple[float, float, float, float]      # theta_i [-], FL FR RL RR


STAND, TROT, RUN, BOUND, PRONK, LIMP, AMBLE, HOP = range(8)
AUTO = 255   # GaitCommand.AUTO: no gait forced, the selector decides

GAITS: tuple[Gait, ...] = (
    Gait("stand", 1.0, 1.0, (0.0, 0.0, 0.0, 0.0)),
    Gait("trot", 0.4, 0.5, (0.0, 0.5, 0.5, 0.0)),
    Gait("run", 0.3, 0.4, (0.0, 0.5, 0.5, 0.0)),
    Gait("bound", 0.4, 0.4, (0.5, 0.5, 0.0, 0.0)),
    Gait("pronk", 0.5, 0.5, (0.0, 0.0, 0.0, 0.0)),
    Gait("limp", 0.4, 0.5, (0.5, 0.5, 0.5, 0.0)),
    Gait("amble", 0.5, 0.625, (0.0, 0.5, 0.25, 0.75)),
    Gait("hop", 0.3, 0.5, (0.0, 0.0, 0.0, 0.0)),
)
NUM_GAITS = len(GAITS)
NAMES: tuple[str, ...] = tuple(g.name for g in GAITS)

# The paper's Table S2 calls the limp gait "Unnatural" (DESIGN section 5).
_ALIASES = {"unnatural": LIMP}


def _frozen(values) -> np.ndarray:
    array = np.array(values, dtype=float)
    array.setflags(write=False)
    return array


# Indexed by gait id, for the batched scheduler.
PERIOD = _frozen([g.period for g in GAITS])           # (NUM_GAITS,)
DUTY = _frozen([g.duty for g in GAITS])               # (NUM_GAITS,)
OFFSETS = _frozen([g.offsets for g in GAITS])         # (NUM_GAITS, 4)


def parse_gait(name: str) -> int:
    """Gait id of a gait name (case and surrounding spaces ignored); ValueError if unknown."""
    key = name.strip().lower()
    if key in NAMES:
        return NAMES.index(key)
    if key in _ALIASES:
        return _ALIASES[key]
    raise ValueError(f"unknown gait {name!r}; known gaits: {', '.join(NAMES)}")
