"""A Franka Panda arm from ``pybullet_data`` moved by inverse kinematics, with a holding grasp.

The arm is position-controlled kinematically: every physics step its joints are set to the
inverse-kinematics solution of the next point of a straight-line Cartesian path, so the
hand follows the path exactly and the run is deterministic. The cubes are ordinary dynamic
bodies; a grasp closes the fingers on the cube and, only if the cube is really between the
fingers, adds a fixed constraint between hand and cube (the "constraint on contact" grasp),
so a held cube moves with the hand, collides with what it meets, and falls when released.
An IK solution that leaves the hand more than ``REACH_TOLERANCE`` from its target is an
unreachable pose, and the primitive fails there.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TypeAlias

import numpy as np
from numpy.typing import NDArray

from nsplan.sim.world import ExecutionFailure, World

PANDA = "franka_panda/panda.urdf"
ARM_JOINTS = tuple(range(7))
FINGER_JOINTS = (9, 10)
HAND_LINK = 11  # panda_grasptarget: the point between the fingertips
REACH_TOLERANCE = 0.01
HOME = (0.0, -1.2, 0.0, -2.8, 0.0, 1.6, math.pi / 4)  # hand tucked in, off the table
SPEED = 0.6
# Joint limits of the Panda's nine movable joints (seven arm joints, two fingers), for the
# null-space IK that keeps solutions near HOME instead of drifting into folded postures.
LOWER = (-2.9671, -1.8326, -2.9671, -3.1416, -2.9671, -0.0873, -2.9671, 0.0, 0.0)
UPPER = (
    2.9671,
    1.8326,
    2.9671,
    0.0,
    2.9671,
    3.8223,
    2.9671,
    0.04,
    0.04,
)  # metres per simulated second along a path
MAX_FINGER = 0.04

Point: TypeAlias = Sequence[float] | NDArray[np.float64]


class Arm:
    """One Panda with its base at ``base`` turned by ``yaw`` radians about z."""

    def __init__(self, world: World, name: str, base: Sequence[float], yaw: float) -> None:
        self.world = world
        self.name = name
        self.base = (float(base[0]), float(base[1]), float(base[2]))
        pb, cid = world.pb, world.client
        orn = pb.getQuaternionFromEuler([0, 0, yaw])
        self.body: int = pb.loadURDF(
            PANDA, list(self.base), orn, useFixedBase=True, physicsClientId=cid
        )
        stand = pb.createVisualShape(
            pb.GEOM_CYLINDER,
            radius=0.11,
            length=0.01,
            rgbaColor=[0.3, 0.3, 0.33, 1],
            physicsClientId=cid,
        )
        pb.createMultiBody(0, -1, stand, [self.base[0], self.base[1], 0.005], physicsClientId=cid)
        # Fingers open along world x (the rows' radial axis) for every arm: the wide hand then
        # stays clear of the neighbouring positions in y.
        self.down = pb.getQuaternionFromEuler([math.pi, 0.0, math.pi / 2])
        for joint, value in zip(ARM_JOINTS, HOME, strict=True):
            pb.resetJointState(self.body, joint, value, physicsClientId=cid)
        self._fingers = MAX_FINGER
        self._set_fingers(MAX_FINGER)
        self.held: int | None = None
        self._constraint: int | None = None
        self.home = self.hand_position()

    def park(self) -> None:
        """Move the hand back to where it started, clear of the table."""
        self.move_to(self.home, "the parking pose")

    # -- kinematics --------------------------------------------------------------------
    def hand_position(self) -> np.ndarray:
        """Return the grasp point's world position."""
        state = self.world.pb.getLinkState(
            self.body, HAND_LINK, computeForwardKinematics=True, physicsClientId=self.world.client
        )
        return np.asarray(state[4], dtype=float)

    def _solve(self, target: np.ndarray, iterations: int = 20) -> None:
        """Set the joints to the IK solution for ``target``, warm-started from the current pose."""
        pb, cid = self.world.pb, self.world.client
        joints = pb.calculateInverseKinematics(
            self.body,
            HAND_LINK,
            target.tolist(),
            self.down,
            lowerLimits=list(LOWER),
            upperLimits=list(UPPER),
            jointRanges=[u - lo for u, lo in zip(UPPER, LOWER, strict=True)],
            restPoses=[*HOME, self._fingers, self._fingers],
            maxNumIterations=iterations,
            residualThreshold=1e-5,
            physicsClientId=cid,
        )
        for joint, value in zip(ARM_JOINTS, joints[: len(ARM_JOINTS)], strict=True):
            pb.resetJointState(self.body, joint, value, physicsClientId=cid)

    def _joints(self) -> list[float]:
        pb, cid = self.world.pb, self.world.client
        return [pb.getJointState(self.body, j, physicsClientId=cid)[0] for j in ARM_JOINTS]

    def _set_joints(self, values: Sequence[float]) -> None:
        for joint, value in zip(ARM_JOINTS, values, strict=True):
            self.world.pb.resetJointState(
                self.body, joint, value, physicsClientId=self.world.client
            )

    def _converge(self, goal: np.ndarray) -> bool:
        for _ in range(3):  # IK from the current pose converges in a few rounds
            self._solve(goal, iterations=100)
        return float(np.linalg.norm(self.hand_position() - goal)) <= REACH_TOLERANCE

    def solve_pose(self, target: Point) -> list[float] | None:
        """Return joint values that put the hand at ``target`` pointing down, or None.

        Tries a warm start from the current posture, then the home posture; the arm is left
        where it was.
        """
        saved = self._joints()
        goal = np.asarray(target, dtype=float)
        solution = None
        for seed in (saved, list(HOME)):
            self._set_joints(seed)
            if self._converge(goal):
                solution = self._joints()
                break
        self._set_joints(saved)
        return solution

    def reaches(self, target: Point) -> bool:
        """Tell whether the hand can be put at ``target`` pointing down."""
        return self.solve_pose(target) is not None

    def move_to(self, target: Point, what: str) -> None:
        """Move the hand along a straight line to ``target``, stepping physics on the way.

        If warm-started IK drifts off the line (a local minimum near a joint limit), the
        rest of the way is a smooth joint-space move to a solution found from the home
        posture, never a jump.
        """
        goal = np.asarray(target, dtype=float)
        solution = self.solve_pose(goal)
        if solution is None:
            raise ExecutionFailure(
                f"unreachable pose for {self.name}: {what} at "
                f"({goal[0]:.2f}, {goal[1]:.2f}, {goal[2]:.2f})"
            )
        start = self.hand_position()
        distance = float(np.linalg.norm(goal - start))
        steps = max(6, int(distance / SPEED * 240))
        for i in range(1, steps + 1):
            s = i / steps
            s = s * s * (3 - 2 * s)  # ease in and out
            self._solve(start + (goal - start) * s)
            self.world.step()
        if not self._converge(goal):
            begin = np.asarray(self._joints())
            end = np.asarray(solution)
            for i in range(1, 121):
                s = i / 120
                self._set_joints((begin + (end - begin) * (s * s * (3 - 2 * s))).tolist())
                self.world.step()
        error = float(np.linalg.norm(self.hand_position() - goal))
        if error > REACH_TOLERANCE:
            raise ExecutionFailure(f"{self.name} stopped {error * 100:.1f} cm short of {what}")

    # -- the gripper -------------------------------------------------------------------
    def _set_fingers(self, width: float) -> None:
        pb, cid = self.world.pb, self.world.client
        for joint in FINGER_JOINTS:
            pb.resetJointState(self.body, joint, width, physicsClientId=cid)
            pb.setJointMotorControl2(
                self.body, joint, pb.POSITION_CONTROL, width, force=20, physicsClientId=cid
            )
        self._fingers = width

    def fingers_to(self, width: float, duration_s: float = 0.25) -> None:
        """Open or close the fingers (each finger's distance from the centre) over time."""
        steps = max(2, int(duration_s * 240))
        start = self._fingers
        for i in range(1, steps + 1):
            self._set_fingers(start + (width - start) * i / steps)
            self.world.step()

    def grasp(self, body: int, half_width: float, tolerance: float) -> None:
        """Close on ``body`` and hold it, if it is really between the fingers."""
        pb, cid = self.world.pb, self.world.client
        self.fingers_to(half_width + 0.001)
        pos, orn = pb.getBasePositionAndOrientation(body, physicsClientId=cid)
        offset = np.asarray(pos, dtype=float) - self.hand_position()
        if float(np.linalg.norm(offset)) > tolerance:
            raise ExecutionFailure(
                f"grasp missed: the object is {np.linalg.norm(offset) * 100:.1f} cm from the "
                "fingers"
            )
        state = pb.getLinkState(self.body, HAND_LINK, physicsClientId=cid)
        inv_pos, inv_orn = pb.invertTransform(state[0], state[1])
        rel_pos, rel_orn = pb.multiplyTransforms(inv_pos, inv_orn, pos, orn)
        self._constraint = pb.createConstraint(
            self.body,
            HAND_LINK,
            body,
            -1,
            pb.JOINT_FIXED,
            [0, 0, 0],
            rel_pos,
            [0, 0, 0],
            rel_orn,
            physicsClientId=cid,
        )
        pb.changeConstraint(self._constraint, maxForce=200, physicsClientId=cid)
        self.held = body

    def release(self) -> None:
        """Drop the constraint and open the fingers."""
        if self._constraint is not None:
            self.world.pb.removeConstraint(self._constraint, physicsClientId=self.world.client)
        self._constraint = None
        self.held = None
        self.fingers_to(MAX_FINGER)
