"""Fixtures of the CAN layer tests (the rig lives in can_rig.py: a unique module name,
since every test folder's conftest is named conftest)."""

from can_rig import rig  # noqa: F401 (the fixture)
