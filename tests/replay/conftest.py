"""Make the shared solved-motion cache importable as ``solved``."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent.parent / "ocp"))
