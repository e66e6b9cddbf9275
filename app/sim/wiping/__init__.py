"""Wiping in MuJoCo (thesis sec. 5.1.1 and 5.2): the board, the stroke, and two controllers.

* :mod:`~app.sim.wiping.board`: the wiping scene's board, tool and contact force
  (:class:`WipingBoard`); :mod:`~app.sim.wiping.pattern`: the stroke learned in the board's
  frame (:class:`WipingPattern`).
* :mod:`~app.sim.wiping.board_task`: :class:`BoardWipingTask` (fig. 5.4), a leader-follower task
  holding the sponge on a board the user moves and tilts (position control, constant press-in).
* The adaptive force controller of sec. 5.2 (:class:`CompliantWiping`, in
  :mod:`~app.sim.wiping.compliant`), built from :mod:`~app.sim.wiping.gains` (actuator gains and
  joint impedance), :mod:`~app.sim.wiping.pid` (normal-force and alignment PIDs),
  :mod:`~app.sim.wiping.records` (sensor noise and the step log), :mod:`~app.sim.wiping.push`
  (scripted pushes) and :mod:`~app.sim.wiping.force_model` (the force predictive model and its
  detector); :mod:`~app.sim.wiping.live` runs it as the studio's live task
  (:class:`CompliantWipingTask`, its two force models trained in the background).
"""

from app.sim.wiping.board import BOARD_POSE, TOOL_IN_BOARD, WipingBoard, pose_rotation
from app.sim.wiping.board_task import BoardWipingTask, wiping_pattern
from app.sim.wiping.compliant import CompliantWiping
from app.sim.wiping.force_model import detector_from_normal, fit_force_model, predicted_normal_force
from app.sim.wiping.gains import ForceControlGains, joint_gains, set_joint_gains
from app.sim.wiping.live import CompliantWipingTask
from app.sim.wiping.pattern import WipingPattern
from app.sim.wiping.push import Push
from app.sim.wiping.records import SensorNoise, StepRecord, WipingLog

__all__ = [
    "BOARD_POSE",
    "TOOL_IN_BOARD",
    "BoardWipingTask",
    "CompliantWiping",
    "CompliantWipingTask",
    "ForceControlGains",
    "Push",
    "SensorNoise",
    "StepRecord",
    "WipingBoard",
    "WipingLog",
    "WipingPattern",
    "detector_from_normal",
    "fit_force_model",
    "joint_gains",
    "pose_rotation",
    "predicted_normal_force",
    "set_joint_gains",
    "wiping_pattern",
]
