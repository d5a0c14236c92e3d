"""The control stage of the pipeline: the control laws.

:mod:`.mpc` computes the offline MPC matrices of Section III-A in NumPy (``A``, ``H``,
``K_mpc``); :mod:`.joint` writes joint-space MPC and MPC-I, :mod:`.task` the task-space
conversions of MPC-I_NIK and MPC-I_IK (with :mod:`.ur_ik`, the closed-form UR inverse
kinematics); :mod:`.functions` turns each law of the registry into a CasADi function.
Nothing is imported here, so that :mod:`.ur_ik` and :mod:`.mpc` load without CasADi.
"""
