"""An arm's joint trajectory as CSV, NPZ or JSON (:class:`~app.sim.kinematics.JointTrajectory`).

- ``joints-csv``: a header row ``time,phase,<joint>...,<joint>.velocity...`` and one row per
  pose, positions [rad] then velocities [rad/s], 17 significant digits (read back exactly);
- ``joints-npz``: ``time`` (n,), ``phase`` (n,), ``positions`` (n, j), ``velocities`` (n, j),
  ``limits`` (j, 2), ``poses`` (n, 7) (forward kinematics [x, y, z, qw, qx, qy, qz]),
  ``joint_names`` (j,) and ``arm`` (text arrays, no pickle), and the IK report: ``report`` (a
  JSON text of :func:`report_dict`);
- ``joints-json``: ``{"skill", "motion", "arm", "joint_names", "time", "phase", "positions",
  "velocities", "limits", "poses", "report"}`` (the limit of an unlimited joint is null).
"""

from __future__ import annotations

import csv
import io
from typing import Any, Literal, get_args

import msgspec
import numpy as np

from app.io.trajectories import TrajectoryFile, motion_stem
from app.sim.kinematics import IkReport, JointTrajectory

JointFormat = Literal["joints-csv", "joints-npz", "joints-json"]
#: Formats a joint trajectory can be exported in.
JOINT_FORMATS: tuple[JointFormat, ...] = get_args(JointFormat)

_MEDIA_TYPES: dict[JointFormat, str] = {
    "joints-csv": "text/csv",
    "joints-npz": "application/octet-stream",
    "joints-json": "application/json",
}


def report_dict(report: IkReport) -> dict[str, Any]:
    """The IK report as plain numbers: errors [m] and [rad], phases, the out-of-reach spans."""
    return {
        "position_tolerance": report.position_tolerance,
        "orientation_tolerance": report.orientation_tolerance,
        "worst_position_error": report.worst_position_error,
        "worst_position_phase": report.worst_position_phase,
        "worst_orientation_error": report.worst_orientation_error,
        "worst_orientation_phase": report.worst_orientation_phase,
        "within_tolerance": report.within_tolerance,
        "out_of_reach": [
            {
                "first_phase": r.first_phase,
                "last_phase": r.last_phase,
                "phase": r.phase,
                "distance": r.distance,
                "angle": r.angle,
            }
            for r in report.out_of_reach
        ],
    }


def encode_joints(joints: JointTrajectory, skill_name: str, motion: str, fmt: JointFormat) -> TrajectoryFile:
    """``joints`` as a ``fmt`` file named after the skill and ``motion`` (``<stem>_joints.<ext>``).

    Raises:
        ValueError: ``fmt`` is not one of :data:`JOINT_FORMATS`.
    """
    if fmt not in JOINT_FORMATS:
        raise ValueError(f"format must be one of {list(JOINT_FORMATS)}, got {fmt!r}")
    arrays = {
        "time": joints.time,
        "phase": joints.phase,
        "positions": joints.positions,
        "velocities": joints.velocities,
        "limits": joints.limits,
        "poses": joints.poses,
    }
    report = report_dict(joints.report)
    if fmt == "joints-csv":
        text = io.StringIO()
        writer = csv.writer(text, lineterminator="\n")
        writer.writerow(
            ["time", "phase", *joints.joint_names, *(f"{n}.velocity" for n in joints.joint_names)]
        )
        table = np.column_stack([joints.time, joints.phase, joints.positions, joints.velocities])
        writer.writerows([f"{v:.17g}" for v in row] for row in table.tolist())
        content = text.getvalue().encode()
    elif fmt == "joints-npz":
        buffer = io.BytesIO()
        np.savez(
            buffer,
            time=joints.time,
            phase=joints.phase,
            positions=joints.positions,
            velocities=joints.velocities,
            limits=joints.limits,
            poses=joints.poses,
            joint_names=np.array(joints.joint_names),
            arm=np.array(joints.arm),
            report=np.array(msgspec.json.encode(report).decode()),
        )
        content = buffer.getvalue()
    else:
        body = {
            "skill": skill_name,
            "motion": motion,
            "arm": joints.arm,
            "joint_names": list(joints.joint_names),
            **{key: value.tolist() for key, value in arrays.items()},
            "report": report,
        }
        content = msgspec.json.encode(body)
    extension = fmt.removeprefix("joints-")
    return TrajectoryFile(f"{motion_stem(skill_name, motion)}_joints.{extension}", content, _MEDIA_TYPES[fmt])
