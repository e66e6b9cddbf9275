"""GUI of the robot and scene: the "Robot and scene" folder.

"Scene" lists every bundled scene of the robots that load here (``reach`` ... for the humanoid,
``aloha/reach`` ... for ALOHA), "Arm" the arms of the chosen scene's robot; "Load scene" loads it
(no skill active), "Play skill here" makes the selected task-space skill the one the chosen
arm plays in it, in the world frame it was taught in (inverse kinematics decides what the other
robot reaches). Loading frames the scene in every browser's camera. A line says which robots cannot load here and how to install them. The
chapter-5 tasks start on the loaded scene's robot.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import mujoco
import numpy as np
import viser

from app.sim.scene import robot_of
from app.studio.camera_panel import CameraPreset

if TYPE_CHECKING:
    from app.studio.front import FrontEnd


#: Direction from the scene's centre to the camera framing it, in units of the scene's extent:
#: in front (-y), to the right (+x) and above, as the studio's initial view.
FRAMING = np.array([0.9, -1.1, 0.7])


def framing(model: mujoco.MjModel) -> CameraPreset:
    """A camera looking at ``model``'s centre from :data:`FRAMING` times its extent (MuJoCo's
    ``<statistic>``)."""
    centre = np.asarray(model.stat.center, dtype=float)
    position = centre + float(model.stat.extent) * FRAMING
    return CameraPreset(
        (float(position[0]), float(position[1]), float(position[2])),
        (float(centre[0]), float(centre[1]), float(centre[2])),
    )


class ScenePanel:
    """The "Robot and scene" folder."""

    def __init__(self, front: FrontEnd) -> None:
        self.front, gui = front, front.server.gui
        robots = front.studio.robots()
        self.arms = {robot.name: robot.arms for robot in robots if robot.missing is None}
        scenes = [scene for robot in robots if robot.missing is None for scene in robot.scenes]
        current = front.studio.simulation().scene_name if front.studio.has_simulation else scenes[0]
        with gui.add_folder("Robot and scene", order=15, expand_by_default=False):
            self.scene = gui.add_dropdown(
                "Scene", scenes, initial_value=current if current in scenes else scenes[0], hint="robot/scene"
            )
            self.arm = gui.add_dropdown("Arm", self.arms[robot_of(self.scene.value)])
            self.load = gui.add_button("Load scene", icon=viser.Icon.WORLD)
            self.play_here = gui.add_button(
                "Play skill here", icon=viser.Icon.ROBOT, hint="The selected skill, on this scene's arm"
            )
            missing = [f"{robot.name}: {robot.missing}" for robot in robots if robot.missing is not None]
            gui.add_markdown(
                "Not installed: " + "; ".join(missing) if missing else "Every robot is installed."
            )
        self.scene.on_update(front.quiet.wrap(lambda _event: self._choose_arms()))
        self.load.on_click(front.callback(self.load_scene))
        self.play_here.on_click(front.callback(self.play_skill_here))

    def follow(self, scene: str) -> None:
        """Show ``scene`` (just loaded, by this panel, a skill or a task) as the chosen one."""
        if scene in self.scene.options and scene != self.scene.value:
            self.front.quiet.assign(self.scene, scene)
            self._choose_arms()

    def _choose_arms(self) -> None:
        arms = self.arms[robot_of(self.scene.value)]
        self.arm.options = arms
        if self.arm.value not in arms:
            self.arm.value = arms[0]

    def load_scene(self) -> None:
        """Load the chosen scene with no skill active; every camera frames it."""
        self.front.show_skill(None)
        self.front.studio.load_scene(self.scene.value)
        self.front.view.apply(framing(self.front.studio.simulation().scene.model))
        self.front.notifier.notify("Scene", f"{self.scene.value} loaded")

    def play_skill_here(self) -> None:
        """Make the selected skill the one the chosen arm plays in the chosen scene."""
        skill = self.front.skill_id
        if skill is None:
            raise ValueError("select a task-space skill first")
        self.front.studio.select(skill, self.scene.value, self.arm.value)
        self.front.notifier.notify("Skill", f"plays on {self.scene.value}, {self.arm.value} arm")
