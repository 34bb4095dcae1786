"""railcorr.interaction — the time-domain vehicle–track interaction (paper §2, §4).

One wheelset passage over the cyclic track with both wheels' non-steady contacts solved in every
step (:class:`Passage`, :func:`run_passage`). The case sections it reads, ``[vehicle]``,
``[rails]`` and ``[run]``, live beside the case (:mod:`railcorr.sections`). See
docs/interaction.md.
"""

from railcorr.interaction.passage import Passage, initial_surfaces, run_passage
from railcorr.interaction.results import PassageResult
from railcorr.interaction.vehicle import RAIL_OF_WHEEL, WHEEL_OF_RAIL, WheelsetDynamics

__all__ = [
    "RAIL_OF_WHEEL",
    "WHEEL_OF_RAIL",
    "Passage",
    "PassageResult",
    "WheelsetDynamics",
    "initial_surfaces",
    "run_passage",
]
