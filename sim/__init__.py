"""Stage 6 of the pipeline: simulation.

A torque-driven MuJoCo model of the arm built from its URDF (:mod:`sim.plant`), the
paper's scenarios as trajectory generators (:mod:`sim.scenarios`), the closed loop that
drives any controller backend (:mod:`sim.closed_loop`), and the experiments of the
paper's Section IV with their metrics, figures and animation (:mod:`sim.experiments`,
:mod:`sim.figures`, :mod:`sim.animation`). Nothing here knows about CasADi: controllers
are used through their ``reset``/``step`` interface.
"""

import os as _os

# Render offscreen on the CPU unless told otherwise (MuJoCo reads this when first imported).
_os.environ.setdefault("MUJOCO_GL", "osmesa")
