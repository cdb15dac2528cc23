"""One topic as the starter sees it before decoding anything: its schema, its timing from the
index, how relevant it is. (How each of its signals is aligned is the check-in's own rule,
:func:`analysis.checkin.alignment.alignment_rule`: the starter asks it, see
:mod:`analysis.checkin.starter.candidates`.)"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from analysis.ingest.timing import Timing

#: schemas of the ROS infrastructure: their fields are not what a check-in measures
INFRASTRUCTURE = ("tf2_msgs/", "rcl_interfaces/", "rosgraph_msgs/", "rosbag2_interfaces/", "diagnostic_msgs/",
                  "lifecycle_msgs/", "tf/msg/tfMessage")
#: topics of the ROS infrastructure, whatever their schema
INFRASTRUCTURE_TOPICS = ("/tf", "/tf_static", "/rosout", "/rosout_agg", "/parameter_events", "/clock")
#: schemas of blobs (images, clouds, maps, video): decoding them costs their size and gives no signal
BLOBS = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage", "sensor_msgs/msg/PointCloud2",
         "nav_msgs/msg/OccupancyGrid", "foxglove.RawImage", "foxglove.CompressedImage", "foxglove.CompressedVideo",
         "foxglove.PointCloud", "foxglove.Grid", "foxglove.VoxelGrid")
#: a topic with at most this many messages is one-shot (latched, configuration): its value holds
ONE_SHOT = 2


@dataclass(frozen=True)
class TopicFacts:
    """One topic as the index tells it (in the first log holding it)."""

    topic: str
    schema: str
    encoding: str
    timing: Timing
    log: Path
    log_span_ns: int  # the span of the log it is in (its channels of two or more messages)
    latched: bool

    @property
    def count(self) -> int:
        return self.timing.count

    @property
    def span_fraction(self) -> float:
        return self.timing.span_ns / self.log_span_ns if self.log_span_ns > 0 else 0.0

    @property
    def infrastructure(self) -> bool:
        return self.schema.startswith(INFRASTRUCTURE) or self.topic in INFRASTRUCTURE_TOPICS

    @property
    def blob(self) -> bool:
        return self.schema in BLOBS

    @property
    def nameable(self) -> bool:
        """A template can name it (a topic is a non-empty name without control characters)."""
        return self.topic.isprintable() and bool(self.topic.strip())

    def relevance(self) -> tuple[bool, bool, bool, bool, int]:
        """Sort key (higher first): nameable and no blob, not infrastructure, spanning most of its log, steady, count."""
        return (self.nameable and not self.blob, not self.infrastructure, self.span_fraction >= 0.5, self.timing.steady,
                self.count)

    @property
    def one_shot(self) -> bool:
        """Published once or twice (a latched or configuration topic): its value holds, it is not sampled."""
        return self.count <= ONE_SHOT or self.timing.period_ns is None

