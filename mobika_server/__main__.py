"""Allows ``python -m mobika_server``."""

import sys

from .launch import main

sys.exit(main())
