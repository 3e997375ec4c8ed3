"""lta_bgs: the bio-inspired gait scheduler (BGS) of LTA.

A ROS-free, batched core (``GaitScheduler``) that turns a velocity command and a gait request
into the gait references beta_L and beta_G (paper, Methods "Bio-inspired Gait Scheduler"); the
gait table lives in ``lta_bgs.gaits``.
"""

from lta_bgs.gaits import NAMES, parse_gait
from lta_bgs.scheduler import BGSParams, GaitOutput, GaitScheduler
from lta_bgs.validation import InputDiagnostics

__all__ = ["BGSParams", "GaitOutput", "GaitScheduler", "InputDiagnostics", "NAMES", "parse_gait"]
