"""mpci-codegen: MPC-I torque controllers for serial arms, compiled to standalone C.

The pipeline, one module per stage:
robot model (:mod:`.robot`) → symbolic dynamics (:mod:`.dynamics`) → control law
(:mod:`.mpc`, :mod:`.laws`) → C emission (:mod:`.emit`) → runtime (:mod:`.runtime`);
:mod:`.reference` is the independent NumPy + Pinocchio implementation of the same laws.
"""

__version__ = "0.1.0"
