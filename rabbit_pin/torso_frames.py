"""The frames rigidly attached to the torso: what may not touch the ground.

Only the feet may touch the ground. The torso's own frames and those of the chains locked
onto it (a third leg, a tail, arms: :func:`rabbit_pin.model.load_biped`'s ``locked``) move
with it; one of them below the ground is a body in the ground. The simulator watches them
(a ``"fall"``, :mod:`rabbit_pin.sim.events`), and a standing start that puts one below
the ground is refused (:func:`rabbit_pin.scenario.standing_start`). Frame origins are
checked, not the bodies' shapes, which the model does not have.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .model import Biped

#: How far below the ground [m] a point may be before it is in it: the simulator's
#: default ``SimulationOptions.ground_tolerance`` and the standing start's check.
GROUND_TOLERANCE = 1e-9


class TorsoFrames:
    """The frames rigidly attached to the torso, the frames of locked chains included.

    Only the feet may touch the ground; one of these reaching it (a locked third leg, a
    tail, a part hanging below the hips) is a fall. Their origins are checked, not the
    bodies' shapes, which the model does not have.

    Attributes
    ----------
    joint
        The torso's joint (the planar base).
    names
        The frames' names.
    hip
        The joint of leg 0's hip, from which the origins are measured.
    positions
        Their origins relative to that hip, in the torso's joint frame (F, 3) [m].
    reach
        The largest distance of an origin from the hip [m]: none of them can reach the
        ground while the hip is higher than this.
    """

    def __init__(self, biped: Biped) -> None:
        model = biped.model
        self.hip = biped.legs[0].hip_joint
        self.joint = int(model.parents[self.hip])
        frames = [f for f in model.frames if f.parentJoint == self.joint]
        # a body's frame first: of two frames at one point it is the one named
        frames.sort(key=lambda f: f.type != pin.FrameType.BODY)
        self.names = tuple(f.name for f in frames)
        origins = np.array([f.placement.translation for f in frames]).reshape(-1, 3)
        self.positions = origins - model.jointPlacements[self.hip].translation
        self.reach = float(np.linalg.norm(self.positions, axis=1).max(initial=0.0))

    def lowest(self, rotation: np.ndarray, hip_height: float) -> tuple[float, int]:
        """Height [m] of the lowest origin and its index in :attr:`names`.

        ``rotation``: the torso's orientation in the world (3, 3); ``hip_height``: the
        height of the hip [m].
        """
        heights = self.positions @ rotation[2] + hip_height
        i = int(np.argmin(heights))
        return float(heights[i]), i

    def lowest_at(self, biped: Biped, q: np.ndarray) -> tuple[float, int]:
        """:meth:`lowest` at a configuration ``q`` of ``biped`` (its base included)."""
        data = biped.create_data()
        pin.forwardKinematics(biped.model, data, q)
        return self.lowest(data.oMi[self.joint].rotation,
                           float(data.oMi[self.hip].translation[2]))
