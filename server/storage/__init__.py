"""Compact binary packing of numeric arrays stored in the database."""
