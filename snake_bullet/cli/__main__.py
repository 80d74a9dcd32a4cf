"""``python -m snake_bullet.cli``: the same entry point as the ``snake-bullet`` script."""

from __future__ import annotations

import sys

from snake_bullet.cli import main

sys.exit(main())
