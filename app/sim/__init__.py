"""MuJoCo simulation of the studio.

Scenes and robot configuration (:mod:`~app.sim.scene`) and task-space control (mink IK and
joint servos, :mod:`~app.sim.controller`); the one real-time loop (:mod:`~app.sim.loop`: thread,
pacing, closure commands, pushes, snapshots, health check) stepping any
:class:`~app.sim.loop.Controller`: the skill runner (:mod:`~app.sim.runner`, reading its skill
from a :mod:`~app.sim.skill_table`) and the chapter-5 live tasks of :mod:`~app.sim.live_tasks`
(leader-follower tasks in :mod:`~app.sim.leader_follower`, the wiping code in
:mod:`~app.sim.wiping`); batch rollouts for experiments (:mod:`~app.sim.rollout`) and the
success checks of generalizers (:mod:`~app.sim.success`).
"""
