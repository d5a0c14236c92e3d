"""The emit stage of the pipeline: C emission.

:func:`emit` writes a generated folder: CasADi's C for every law with our trigonometry
(:mod:`.trig`), the stateful API (:mod:`.stateful`), the example program (:mod:`.example`),
the firmware files and the JSON metadata (:mod:`.metadata`), all rendered from the
package's templates (:mod:`.c_text`).
"""

from .generate import FILE_TEMPLATES, EmitResult, emit

__all__ = ["emit", "EmitResult", "FILE_TEMPLATES"]
