"""The demo's space robot, configured like any other robot: its shipped URDF
(``analysis_YAMLs/robots/breve.urdf``: a free-flying 500 kg cube base carrying a 7-DOF arm with a
camera at its end), its root, EE frame, reach origin and a well-conditioned home pose.

The demo's check-in template names the same model (``witnesses.model``); the simulator loads it
from :data:`BREVE`. Nothing outside ``analysis/demo`` knows these names.
"""
from __future__ import annotations

from analysis.resources import ROBOTS
from analysis.robot import RobotConfig, RobotModel

#: The URDF of the space robot (a shipped file beside the Panda's).
BREVE_URDF = ROBOTS / "breve.urdf"
#: The EE frame: the camera the inspection pass points at its target.
CAMERA_FRAME = "camera"
#: The reach origin: the shoulder, where the arm meets the base.
SHOULDER_FRAME = "shoulder"

#: The built-in space robot: a free flyer carrying a 7-DOF arm with a camera at the EE; home is
#: the shoulder pitched, the elbow and wrist bent (zero arm angles are the straight arm: the
#: reach singularity).
BREVE = RobotConfig(
    urdf=BREVE_URDF,
    root="free_flyer",
    ee_frame=CAMERA_FRAME,
    reach_origin=SHOULDER_FRAME,
    home=(0.0, -0.6, 0.0, 1.4, 0.0, -0.8, 0.0),
    name="breve",
)


def breve() -> RobotModel:
    """The space robot's model, loaded (about a millisecond; one per process or thread)."""
    return RobotModel.from_config(BREVE)
