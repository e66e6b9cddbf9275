"""Compliant wiping in the studio (sec. 5.2, fig. 5.13/5.14): a person's push with the push tool,
the arm yielding without flying, and the two-model recovery back to stiff wiping.

The force models train once per process (about 15 s of CPU, shared with the other tests that
need them); each push run then simulates 6 s.
"""

from __future__ import annotations

import numpy as np
import pytest

from app.sim.grip import PERSON_FORCE, PERSON_REACH
from app.sim.loop import SimulationLoop
from app.sim.scene import Scene
from app.sim.wiping import live
from app.sim.wiping.live import CompliantWipingTask

#: Peak in-plane tracking error [m] a push of the tool's full reach may cause: measured 84 mm
#: (along the board) and 103 mm (upwards); 0.4 m before the grip and the damping floor.
MAX_TRACKING_ERROR = 0.13
#: Seconds after the release within which the task is back to stiff wiping (measured 0.3-0.8 s).
RECOVERY = 2.0


@pytest.fixture(scope="module")
def trained() -> live.TrainedForceModels:
    return live.force_model_training(0).wait(300)


def test_the_training_push_ends_in_the_dead_lock_the_second_model_learns(trained):
    assert trained.alarmed  # the person's push made the first model's detector alarm
    assert trained.detector.threshold < 0.0
    assert len(trained.mixture.models) == 2


@pytest.mark.parametrize("direction", [(0.0, 1.0, 0.0), (0.0, 0.0, 1.0)], ids=["along", "up"])
def test_a_push_of_the_full_reach_goes_compliant_without_flying_and_recovers(trained, direction):
    task = CompliantWipingTask(Scene.load("wiping"))
    loop = SimulationLoop(task, realtime=False)
    loop.run_for(3.0)  # approach, then stiff wiping with the models attached
    assert task.status().stage == "wiping" and task.status().readout["model_ready"] == 1.0
    task.grab_hand(PERSON_REACH * np.asarray(direction))
    stages, errors, pushes = [], [], []
    for tick in range(500):
        if tick == 150:  # a 1.5 s push
            task.release_hand()
        loop.run_for(0.01)
        status = task.status()
        stages.append(status.stage)
        errors.append(status.readout["tracking_error"])
        pushes.append(status.readout["push_force"])
    assert max(pushes[:150]) <= PERSON_FORCE + 1e-9 and max(pushes) > 30.0
    assert max(pushes[151:]) == 0.0  # let go
    assert max(errors) < MAX_TRACKING_ERROR
    changes = [s for i, s in enumerate(stages) if i == 0 or s != stages[i - 1]]
    assert changes == ["wiping", "compliant", "recovering", "wiping"], changes
    assert "compliant" in stages[:150]  # the push itself is found abnormal
    back = next(i for i in range(150, 500) if stages[i] == "wiping")
    assert (back - 150) * task.control_dt < RECOVERY
    status = task.status()
    assert status.readout["recovery_time"] == pytest.approx((back - 150) * task.control_dt, abs=0.015)
    assert status.readout["stiffness"] == 1.0 and status.readout["tracking_error"] < 0.03
    assert loop.resets == 0
