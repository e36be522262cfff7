"""How a flight is clocked: lockstep (the default) or free-running, and the free mode's limits.

``lockstep``: every node waits for stamp-matched messages on reliable topics; simulated time
only; the graph's bag equals the engine's byte for byte. ``free``: the flight-stack way; each
node runs on its own loop on the host's clock, uses the newest value of each input and watches
its age, fails safe when it is too old, and the run reports its measured latency and losses
(docs: Explanation, *Free-running timing*). Every limit here is declared once; the nodes' ROS parameters,
``tiltrotor fly``'s flags and the bag's run record are made from these declarations.

Values marked [project] are this project's choices, set from the systems users know: PX4 fails
offboard control after 1 s without set points, the Crazyflie levels after 0.5 s without a set
point and stops the motors after 2 s; our state arrives at 1 kHz, so the ladder is scaled down.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..core import fields
from ..core.fields import declared

TIMINGS = ("lockstep", "free")


@dataclass(frozen=True)
class FreeTiming:
    """The free-running mode's rates, limits and fault injection (unused in lockstep)."""

    gait_rate_hz: float = declared(1000.0, "free timing: the gait scheduler's loop rate", unit="Hz",
                                   gt=0.0, le=10_000.0, source="project")  # fmt: skip
    reference_rate_hz: float = declared(1000.0, "free timing: the reference generator's loop rate",
                                        unit="Hz", gt=0.0, le=10_000.0, source="project")  # fmt: skip
    set_point_lead_s: float = declared(0.01, "free timing: the gait scheduler and the reference "
                                       "generator publish each value up to this long before its "
                                       "stamp, waking every half of it (consumers take the newest "
                                       "value stamped at or before the time they need)", unit="s",
                                       ge=0.0, le=1.0, source="project")  # fmt: skip
    start_lead_s: float = declared(0.3, "free timing: the plant announces the flight's t = 0 this "
                                   "long ahead, so every node's loop is running by then", unit="s",
                                   gt=0.0, le=60.0, source="project")  # fmt: skip
    state_timeout_s: float = declared(0.02, "free timing: odometry older than this -> the controller "
                                      "holds (hover speeds of the current tilts, level)", unit="s",
                                      gt=0.0, source="project")  # fmt: skip
    state_lost_s: float = declared(0.5, "free timing: odometry older than this -> the controller "
                                   "stops the rotors (minimum speed)", unit="s", gt=0.0,
                                   source="project")  # fmt: skip
    reference_timeout_s: float = declared(0.1, "free timing: a reference older than this -> hold the "
                                          "last position", unit="s", gt=0.0, source="project")  # fmt: skip
    tilt_timeout_s: float = declared(0.1, "free timing: a tilt set point older than this -> hold it "
                                     "with zero rate", unit="s", gt=0.0, source="project")  # fmt: skip
    command_timeout_s: float = declared(0.02, "free timing: no new rotor command for this long -> the "
                                        "plant reports 'command lost'", unit="s", gt=0.0,
                                        source="project")  # fmt: skip
    realtime_priority: int = declared(50, "free timing: run each node's threads on SCHED_FIFO at "
                                      "this priority while its loops run (1-99; 50 as "
                                      "ros2_control's controller manager; 0: the default "
                                      "scheduler); needs CAP_SYS_NICE or an rtprio limit (ulimit "
                                      "-r), else one warning and the default scheduler",
                                      ge=0, le=99, source="project")  # fmt: skip
    odom_loss: float = declared(0.0, "free timing, fault injection: the plant drops this fraction of "
                                "its odometry messages at random (seeded by odom_loss_seed)", ge=0.0,
                                lt=1.0, source="project")  # fmt: skip
    odom_loss_seed: int = declared(0, "free timing: seed of the injected odometry loss", ge=0,
                                   source="project")  # fmt: skip

    def __post_init__(self) -> None:
        fields.validate(self)
        if not self.state_timeout_s < self.state_lost_s:
            raise ValueError(f"need state_timeout_s < state_lost_s, got {self.state_timeout_s!r} "
                             f"and {self.state_lost_s!r}")  # fmt: skip
