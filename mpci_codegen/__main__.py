"""``python -m mpci_codegen``: the command line."""

import sys

from .cli import main

sys.exit(main())
