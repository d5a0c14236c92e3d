"""The sim stage of the pipeline: the simulation library.

A torque-driven MuJoCo model of the arm built from its URDF (:mod:`sim.plant`), the
paper's scenarios as trajectory generators (:mod:`sim.scenarios`), the closed loop that
drives any controller (:mod:`sim.closed_loop`), the metrics, figures and animation
(:mod:`sim.metrics`, :mod:`sim.figures`, :mod:`sim.animation`), and the runs of one
configuration (:mod:`sim.simulate`, :mod:`sim.task_line`). The experiments and studies built
on it are the next stage (:mod:`mpci_codegen.experiments`). Nothing here knows about CasADi:
controllers are used through their ``reset``/``step`` interface.
"""

import os as _os

# Render offscreen on the CPU unless told otherwise (MuJoCo reads this when first imported).
_os.environ.setdefault("MUJOCO_GL", "osmesa")
