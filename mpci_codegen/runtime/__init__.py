"""The runtime stage of the pipeline: run a generated folder from Python (NumPy and a C compiler only).

:class:`GeneratedLibrary` compiles and loads a folder's C and calls its laws through
ctypes with checked inputs; the controllers (:mod:`.controllers`) keep the state between
steps and apply the safety rules (:mod:`.safety`) over any backend; the stateful
controllers (:mod:`.stateful`) drive the generated C API instead; the constrained laws
(:mod:`.constrained`) have their stateless call and their stateful controller.
"""

from .constrained import ConstrainedController, ConstrainedLaw
from .controllers import JointMPC, JointMPCI, TaskIK, TaskNIK
from .library import GeneratedLibrary
from .stateful import (
    StatefulJointMPC,
    StatefulJointMPCI,
    StatefulTaskIK,
    StatefulTaskNIK,
    stateful_controller,
)

__all__ = [
    "GeneratedLibrary",
    "ConstrainedLaw",
    "ConstrainedController",
    "JointMPC",
    "JointMPCI",
    "TaskNIK",
    "TaskIK",
    "StatefulJointMPC",
    "StatefulJointMPCI",
    "StatefulTaskNIK",
    "StatefulTaskIK",
    "stateful_controller",
]
