"""Fixtures of the report tests (the world lives in report_world.py: a unique module name)."""

from report_world import world  # noqa: F401 (the fixture)
