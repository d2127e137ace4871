"""Audit trail: append-only and hash-chained, so that altering any row is detectable."""
