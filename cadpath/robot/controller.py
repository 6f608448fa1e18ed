"""The frame a robot controller composes its poses in, and how it sits on the URDF model.

A UR controller reads every pose (``movel`` targets, feature frames, points taught on the
pendant) in its Base frame. That is the URDF link ``base``, which is the model's ``base_link``
turned by 180 degrees about z: ``T_base_link_controller = Rz(pi)``. It is also the base of the
Denavit-Hartenberg parameters the closed-form IK uses. This module is the one place that knows it;
every exporter, the calibration from taught points and the IK go through it.

RAPID work objects and KRL ``$BASE`` frames are written relative to the same frame: the robot's
base frame as the checked model defines it (x forward from the base, z up).
"""

from __future__ import annotations

import numpy as np

from cadpath.checks import FloatArray
from cadpath.path.frames import invert_pose

#: ``T_base_link_controller``: the controller's Base frame in the URDF ``base_link`` frame, Rz(pi).
T_BASE_LINK_CONTROLLER: FloatArray = np.diag([-1.0, -1.0, 1.0, 1.0])
T_BASE_LINK_CONTROLLER.flags.writeable = False


def controller_base(T_world_base_link: FloatArray) -> FloatArray:
    """``T_world_controller``: the controller's Base frame in the world, shape (4, 4) [m].

    Args:
        T_world_base_link: the robot's URDF ``base_link`` in the world (the project's robot base),
            shape (4, 4) [m].
    """
    return np.asarray(T_world_base_link, dtype=np.float64) @ T_BASE_LINK_CONTROLLER


def in_controller(T_world_base_link: FloatArray, T_world_x: FloatArray) -> FloatArray:
    """Poses ``T_world_x`` (4, 4) or (N, 4, 4) expressed in the controller's Base frame [m]."""
    return invert_pose(controller_base(T_world_base_link)) @ T_world_x
