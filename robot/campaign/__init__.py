"""``mbd campaign``: many faults, alone, two at once, during a repair and the supervisor's own death,
injected into a live stack and judged from the supervisor's event log, its history and the process
table (docs/reliability.md, "The fault campaign")."""

from mbd.robot.campaign.checks import lost_history, overlapping_repairs, strong_closure, wrong_restarts
from mbd.robot.campaign.draw import Episode, Fault, draw_schedule

__all__ = [
    "Episode",
    "Fault",
    "draw_schedule",
    "overlapping_repairs",
    "lost_history",
    "strong_closure",
    "wrong_restarts",
]
