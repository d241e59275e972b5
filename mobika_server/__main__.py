"""Allows ``python -m mobika_server``."""

import gc
import sys

gc.disable()  # none of the start-up's collections (0.15 s CPU, ~1,300 cycles found): see api.server.serve
from .cli import main  # noqa: E402

sys.exit(main())
