"""``python -m training.cli``: the same entry point as the ``snake-bullet`` script."""

from __future__ import annotations

import sys

from training.cli import main

sys.exit(main())
