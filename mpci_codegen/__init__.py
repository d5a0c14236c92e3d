"""mpci-codegen: MPC-I torque controllers for serial arms, compiled to standalone C.

The subpackages are the pipeline, each importing only the ones before it:

* :mod:`.model` — the robot (Pinocchio) and its symbolic dynamics (CasADi SX);
* :mod:`.control` — the offline MPC matrices and the control laws as CasADi functions;
* :mod:`.emit` — the C files of a generated folder, with its header, stateful API and JSON;
* :mod:`.runtime` — a generated folder compiled, loaded and driven from Python (NumPy only);
* :mod:`.check` — the independent NumPy reference, verify, bench and firmware measurements;
* :mod:`.sim` — the MuJoCo plant, the paper's scenarios and experiments.

Beneath them, the descriptions every stage reads: :mod:`.config` (the TOML configuration),
:mod:`.laws` (one registry entry per law), :mod:`.status` (the C API's status codes),
:mod:`.limits` (the run-time limits) and :mod:`.errors`. Importing this package imports
none of them.
"""

__version__ = "0.1.0"
