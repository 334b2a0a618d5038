"""ROS-free algorithms of cpt_declare (numpy only; never imports rclpy).

Declarators turn the stream of LCDPs into one source declaration: ``siz_t`` (Li et al. Eqs. 1–3),
``joe2005`` (Farrell, Pang & Li 2005) and ``refined`` (cpt). Build one with ``make_declarator``.
"""

from .joe2005 import Joe2005
from .methods import METHODS, make_declarator
from .refined import Refined
from .siz_t import SizT
from .types import Declaration, Declarator, DeclareParams, LcdpRecord, Zone, as_record

__all__ = [
    "METHODS",
    "Declaration",
    "Declarator",
    "DeclareParams",
    "Joe2005",
    "LcdpRecord",
    "Refined",
    "SizT",
    "Zone",
    "as_record",
    "make_declarator",
]
