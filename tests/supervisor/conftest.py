"""Fixtures of the supervisor tests (the loop rig lives in loop_rig.py: a unique module
name, since every test folder's conftest is named conftest)."""

from loop_rig import rig, shared_rig  # noqa: F401 (the fixtures)
