"""Fixtures of the console tests (they live in console_world.py: a unique module name,
since every test folder's conftest is named conftest)."""

from console_world import (  # noqa: F401 (the fixtures)
    browser_type_launch_args,
    screenshots,
    tablet,
    world,
)
