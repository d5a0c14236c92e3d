"""The model stage of the pipeline: the robot model and the symbolic algebra built on it.

:mod:`.robot` loads a serial arm through Pinocchio (the numerical authority on its
dynamics); :mod:`.dynamics` writes its inverse dynamics, kinematics and Jacobians in CasADi
SX; :mod:`.se3`, :mod:`.vec3` and :mod:`.linalg` are the small SE(3), 3-vector and linear
solve algebra those expressions are made of.
"""

from .robot import ROBOTS, RobotModel, load_robot, robot_for

__all__ = ["ROBOTS", "RobotModel", "load_robot", "robot_for"]
